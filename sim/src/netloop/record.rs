//! Per-tick records of a run, shared by the offline simulator, the networked client
//! and server, and the checker. Formatting and parsing of the CSV columns live here
//! (pure string work); the shells do the file I/O.

use crate::plant::Axis;

/// Flag bit: the tick missed its real-time deadline.
pub const FLAG_DEADLINE_MISSED: u32 = 1 << 1;
/// Flag bit: the commanded force was clamped (same bit as
/// [`super::client_step::FLAG_CLAMPED`]).
pub const FLAG_CLAMPED_ALIAS: u32 = super::client_step::FLAG_CLAMPED;
/// Flag bit: the remote velocity was held from an earlier tick (data late or lost).
pub const FLAG_XJ_HELD: u32 = 1 << 2;
/// Flag bit: the applied VE force was held from an earlier tick.
pub const FLAG_C_HELD: u32 = 1 << 3;
/// Flag bit: the run was stopped at this tick for safety (diverging).
pub const FLAG_SAFETY_STOP: u32 = 1 << 4;

/// One user's view of one tick. Forces in N, velocities in m/s.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct UserRow {
    /// Tick number n.
    pub tick: u64,
    /// Nominal time n·T in s.
    pub t_s: f64,
    /// Human force `R_i[n]`, N.
    pub r: [f64; 3],
    /// Device velocity `X_i[n]`, m/s.
    pub x: [f64; 3],
    /// Coupling input `O_i[n]`, m/s.
    pub o: [f64; 3],
    /// Coupling force `Y_i[n]`, N.
    pub y: [f64; 3],
    /// VE force applied over this tick, N.
    pub c: [f64; 3],
    /// Remote tick whose `X_j` was used (None: no sample yet, 0 used).
    pub xj_tick: Option<u64>,
    /// Server tick whose `C_i` was applied (None: none yet, 0 applied).
    pub c_tick: Option<u64>,
    /// Lateness of the tick's start against its deadline, µs (0 offline/lockstep).
    pub late_us: f64,
    /// Flag bits (`FLAG_*`).
    pub flags: u32,
}

/// The server's view of one VE tick.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ServerRow {
    /// VE tick number m.
    pub tick: u64,
    /// Nominal time m·T in s.
    pub t_s: f64,
    /// `Y_1` used, N.
    pub y1: [f64; 3],
    /// `Y_2` used, N.
    pub y2: [f64; 3],
    /// VE integrator state `V_1[m]`.
    pub v: [f64; 3],
    /// `C_1[m]`, N (`C_2 = −C_1`).
    pub c1: [f64; 3],
    /// Client tick of the `Y_1` used.
    pub y1_tick: Option<u64>,
    /// Client tick of the `Y_2` used.
    pub y2_tick: Option<u64>,
    /// Flag bits.
    pub flags: u32,
}

fn tick_str(t: Option<u64>) -> String {
    t.map(|v| v.to_string()).unwrap_or_else(|| "-1".to_string())
}

fn parse_tick(s: &str) -> Result<Option<u64>, String> {
    if s == "-1" {
        Ok(None)
    } else {
        s.parse::<u64>()
            .map(Some)
            .map_err(|_| format!("bad tick '{s}'"))
    }
}

fn parse_f(s: &str) -> Result<f64, String> {
    s.parse::<f64>().map_err(|_| format!("bad number '{s}'"))
}

/// Column names of `user1.csv` / `user2.csv`.
pub fn user_header() -> Vec<String> {
    let mut h = vec!["tick".to_string(), "t_s".to_string()];
    for a in Axis::ALL {
        for c in ["R", "X", "O", "Y", "C", "xj_tick", "c_tick"] {
            h.push(format!("{c}_{}", a.suffix()));
        }
    }
    h.push("late_us".into());
    h.push("flags".into());
    h
}

/// Column names of `server.csv`.
pub fn server_header() -> Vec<String> {
    let mut h = vec!["tick".to_string(), "t_s".to_string()];
    for a in Axis::ALL {
        for c in ["Y1", "Y2", "V", "C1", "y1_tick", "y2_tick"] {
            h.push(format!("{c}_{}", a.suffix()));
        }
    }
    h.push("flags".into());
    h
}

/// Formats a float so that parsing it back gives the identical `f64`
/// (Rust's shortest round-trip representation).
fn f(v: f64) -> String {
    format!("{v:?}")
}

impl UserRow {
    /// The row as CSV fields, in [`user_header`] order.
    pub fn fields(&self) -> Vec<String> {
        let mut out = vec![self.tick.to_string(), f(self.t_s)];
        for a in 0..3 {
            out.push(f(self.r[a]));
            out.push(f(self.x[a]));
            out.push(f(self.o[a]));
            out.push(f(self.y[a]));
            out.push(f(self.c[a]));
            out.push(tick_str(self.xj_tick));
            out.push(tick_str(self.c_tick));
        }
        out.push(f(self.late_us));
        out.push(self.flags.to_string());
        out
    }

    /// Parses fields in [`user_header`] order.
    pub fn parse(fields: &[&str]) -> Result<UserRow, String> {
        if fields.len() != user_header().len() {
            return Err(format!(
                "expected {} columns, got {}",
                user_header().len(),
                fields.len()
            ));
        }
        let mut r = UserRow {
            tick: fields[0]
                .parse()
                .map_err(|_| format!("bad tick '{}'", fields[0]))?,
            t_s: parse_f(fields[1])?,
            ..Default::default()
        };
        for a in 0..3 {
            let b = 2 + 7 * a;
            r.r[a] = parse_f(fields[b])?;
            r.x[a] = parse_f(fields[b + 1])?;
            r.o[a] = parse_f(fields[b + 2])?;
            r.y[a] = parse_f(fields[b + 3])?;
            r.c[a] = parse_f(fields[b + 4])?;
            if a == 0 {
                r.xj_tick = parse_tick(fields[b + 5])?;
                r.c_tick = parse_tick(fields[b + 6])?;
            }
        }
        r.late_us = parse_f(fields[23])?;
        r.flags = fields[24]
            .parse()
            .map_err(|_| format!("bad flags '{}'", fields[24]))?;
        Ok(r)
    }
}

impl ServerRow {
    /// The row as CSV fields, in [`server_header`] order.
    pub fn fields(&self) -> Vec<String> {
        let mut out = vec![self.tick.to_string(), f(self.t_s)];
        for a in 0..3 {
            out.push(f(self.y1[a]));
            out.push(f(self.y2[a]));
            out.push(f(self.v[a]));
            out.push(f(self.c1[a]));
            out.push(tick_str(self.y1_tick));
            out.push(tick_str(self.y2_tick));
        }
        out.push(self.flags.to_string());
        out
    }

    /// Parses fields in [`server_header`] order.
    pub fn parse(fields: &[&str]) -> Result<ServerRow, String> {
        if fields.len() != server_header().len() {
            return Err(format!(
                "expected {} columns, got {}",
                server_header().len(),
                fields.len()
            ));
        }
        let mut r = ServerRow {
            tick: fields[0]
                .parse()
                .map_err(|_| format!("bad tick '{}'", fields[0]))?,
            t_s: parse_f(fields[1])?,
            ..Default::default()
        };
        for a in 0..3 {
            let b = 2 + 6 * a;
            r.y1[a] = parse_f(fields[b])?;
            r.y2[a] = parse_f(fields[b + 1])?;
            r.v[a] = parse_f(fields[b + 2])?;
            r.c1[a] = parse_f(fields[b + 3])?;
            if a == 0 {
                r.y1_tick = parse_tick(fields[b + 4])?;
                r.y2_tick = parse_tick(fields[b + 5])?;
            }
        }
        r.flags = fields[20]
            .parse()
            .map_err(|_| format!("bad flags '{}'", fields[20]))?;
        Ok(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn user_row_round_trips_bit_exactly() {
        let row = UserRow {
            tick: 7,
            t_s: 0.07,
            r: [1.0, 0.0, 0.0],
            x: [0.1 + 0.2, -1e-300, 0.0],
            o: [1.0 / 3.0, 0.0, 0.0],
            y: [std::f64::consts::PI, 0.0, 0.0],
            c: [-2.5e-17, 0.0, 0.0],
            xj_tick: Some(6),
            c_tick: None,
            late_us: 12.5,
            flags: 3,
        };
        let fields = row.fields();
        let refs: Vec<&str> = fields.iter().map(|s| s.as_str()).collect();
        assert_eq!(UserRow::parse(&refs).unwrap(), row);
        assert_eq!(fields.len(), user_header().len());
    }

    #[test]
    fn server_row_round_trips() {
        let row = ServerRow {
            tick: 3,
            t_s: 0.003,
            y1: [0.3, 0.0, 0.0],
            y2: [-0.3, 0.0, 0.0],
            v: [1e-3, 0.0, 0.0],
            c1: [0.01, 0.0, 0.0],
            y1_tick: Some(3),
            y2_tick: Some(2),
            flags: 0,
        };
        let fields = row.fields();
        let refs: Vec<&str> = fields.iter().map(|s| s.as_str()).collect();
        assert_eq!(ServerRow::parse(&refs).unwrap(), row);
    }

    #[test]
    fn short_rows_are_errors() {
        assert!(UserRow::parse(&["1", "2"]).is_err());
        assert!(ServerRow::parse(&["x"; 21]).is_err());
    }
}
