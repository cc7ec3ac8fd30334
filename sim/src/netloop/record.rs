//! Per-tick records of a run, shared by the offline simulator, the networked client
//! and server, and the checker. Formatting and parsing of the CSV columns live here
//! (pure string work); the shells do the file I/O.

use crate::plant::Axis;

/// Flag bit: the commanded force was clamped at the force limit on some axis.
pub const FLAG_CLAMPED: u32 = 1 << 0;
/// Flag bit: the tick missed its real-time deadline.
pub const FLAG_DEADLINE_MISSED: u32 = 1 << 1;
/// Flag bit: the remote velocity was held from an earlier tick (data late or lost).
pub const FLAG_XJ_HELD: u32 = 1 << 2;
/// Flag bit: the applied VE force was held from an earlier tick.
pub const FLAG_C_HELD: u32 = 1 << 3;
/// Flag bit: the run was stopped at this tick for safety (diverging).
pub const FLAG_SAFETY_STOP: u32 = 1 << 4;
/// Flag bit (server rows): a user's coupling force was held from an earlier tick.
pub const FLAG_Y_HELD: u32 = 1 << 5;
/// Flag bit: degraded — the force watchdog ([`super::watchdog`]) was limiting the
/// force at this tick (user rows), or the server withheld this tick's downlinks
/// because the other user has been silent (server rows).
pub const FLAG_WATCHDOG: u32 = 1 << 6;
/// User row: the playout buffer's sample (tick n − D) had not arrived; an older one
/// was used (real-time playout policy).
pub const FLAG_PLAYOUT_LATE: u32 = 1 << 7;

/// User row: the client did not run this tick (it was stalled for longer than the
/// watchdog trip time and resynchronised to the wall-clock tick instead of running
/// the owed ticks against stale forces). The device held the last applied force
/// over it (zero-order hold), the coupling was not stepped (`O`, `Y` are the held
/// previous values) and no uplink was sent.
pub const FLAG_SKIPPED: u32 = 1 << 8;
/// User row: a discontinuity at which the watchdog rebased (its output continues
/// from the force the device holds and the gap to the commanded force closes at the
/// step bound): the first tick run after skipped ones, or (real time) a VE force at
/// least 2 VE ticks newer than the last one applied (VE ticks never applied: a held
/// tick, a loss, a backlog arriving at once).
pub const FLAG_RESYNC: u32 = 1 << 9;
/// User row: the freshest VE force was older than the watchdog trip time at this
/// tick (real time: measured on the wall clock). The watchdog's input, recorded so
/// that the replay makes the same decision.
pub const FLAG_STALE: u32 = 1 << 10;
/// Server row: user 1's uplinks were older than the watchdog trip time at this VE
/// tick: its `Y_1` is held, then faded to zero (same rule as the client's watchdog).
pub const FLAG_Y1_STALE: u32 = 1 << 11;
/// Server row: as [`FLAG_Y1_STALE`] for user 2.
pub const FLAG_Y2_STALE: u32 = 1 << 12;
/// User row: the virtual coupling was held at this tick (`O`, `Y` are the previous
/// tick's; its state did not change) because the previous tick's VE force was stale
/// ([`FLAG_STALE`]): the coupling does not integrate the device's motion against a
/// partner whose data has stopped, so no stretch (energy) builds up over an outage.
pub const FLAG_COUPLING_HELD: u32 = 1 << 13;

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
    /// Passivity observer (Hannaford–Ryu, thesis (1-8)): energy delivered by this
    /// user's device into the rest of the loop up to and including this tick,
    /// `T·Σ C·X`, J. Negative means the rest of the loop has produced energy.
    pub po_energy_j: f64,
    /// Force actually applied to the device over this tick, after the watchdog, the
    /// ramp and the clamp: `Ks·(R − C_limited)` clamped, N (columns `F_x`, `F_y`,
    /// `F_z`, after `po_energy_j`).
    pub f: [f64; 3],
    /// The TDPA passivity controller's damper α at this tick, N·s/m (0 when it did
    /// not act, and for the other schemes; column `alpha_ns_per_m`).
    pub alpha_ns_per_m: f64,
    /// The TDPA observer after control, `W_i(n) = E_in,j(s − 1) − E_out,i(n)`, J (0
    /// for the other schemes; column `tdpa_w_j`; see
    /// [`super::scheme::tdpa`]).
    pub tdpa_w_j: f64,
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

/// Per-axis columns of a user file, in order (each gets a `_x`, `_y`, `_z` suffix).
const USER_AXIS_COLUMNS: [&str; 7] = ["R", "X", "O", "Y", "C", "xj_tick", "c_tick"];
/// Per-axis columns of the server file, in order.
const SERVER_AXIS_COLUMNS: [&str; 6] = ["Y1", "Y2", "V", "C1", "y1_tick", "y2_tick"];

fn header(axis_columns: &[&str], tail: &[&str]) -> Vec<String> {
    let mut h = vec!["tick".to_string(), "t_s".to_string()];
    for a in Axis::ALL {
        for c in axis_columns {
            h.push(format!("{c}_{}", a.suffix()));
        }
    }
    h.extend(tail.iter().map(|t| t.to_string()));
    h
}

/// Column names of `user1.csv` / `user2.csv`.
pub fn user_header() -> Vec<String> {
    header(
        &USER_AXIS_COLUMNS,
        &[
            "late_us",
            "flags",
            "po_energy_j",
            "F_x",
            "F_y",
            "F_z",
            "alpha_ns_per_m",
            "tdpa_w_j",
        ],
    )
}

/// Column names of `server.csv`.
pub fn server_header() -> Vec<String> {
    header(&SERVER_AXIS_COLUMNS, &["flags"])
}

/// Writes fields in header order. Floats use Rust's shortest round-trip form, so
/// parsing them back gives the identical `f64`; a missing tick is written as -1.
struct Out(Vec<String>);

impl Out {
    fn f(&mut self, v: f64) {
        self.0.push(format!("{v:?}"));
    }
    fn tick(&mut self, t: Option<u64>) {
        self.0
            .push(t.map_or_else(|| "-1".to_string(), |v| v.to_string()));
    }
    fn u(&mut self, v: u64) {
        self.0.push(v.to_string());
    }
}

/// Reads fields in header order, mirroring [`Out`].
struct In<'a> {
    fields: &'a [&'a str],
    next: usize,
}

impl<'a> In<'a> {
    fn new(fields: &'a [&'a str], expected: usize) -> Result<In<'a>, String> {
        if fields.len() != expected {
            return Err(format!("expected {expected} columns, got {}", fields.len()));
        }
        Ok(In { fields, next: 0 })
    }
    fn raw(&mut self) -> &'a str {
        let s = self.fields[self.next];
        self.next += 1;
        s
    }
    fn f(&mut self) -> Result<f64, String> {
        let s = self.raw();
        s.parse::<f64>().map_err(|_| format!("bad number '{s}'"))
    }
    fn u(&mut self) -> Result<u64, String> {
        let s = self.raw();
        s.parse::<u64>().map_err(|_| format!("bad integer '{s}'"))
    }
    fn tick(&mut self) -> Result<Option<u64>, String> {
        let s = self.raw();
        if s == "-1" {
            Ok(None)
        } else {
            s.parse::<u64>()
                .map(Some)
                .map_err(|_| format!("bad tick '{s}'"))
        }
    }
}

const USER_COLUMNS: usize = 2 + 3 * USER_AXIS_COLUMNS.len() + 3 + 3 + 2;
const SERVER_COLUMNS: usize = 2 + 3 * SERVER_AXIS_COLUMNS.len() + 1;

impl UserRow {
    /// The row as CSV fields, in [`user_header`] order.
    pub fn fields(&self) -> Vec<String> {
        let mut o = Out(Vec::with_capacity(USER_COLUMNS));
        o.u(self.tick);
        o.f(self.t_s);
        for a in 0..3 {
            for v in [self.r[a], self.x[a], self.o[a], self.y[a], self.c[a]] {
                o.f(v);
            }
            o.tick(self.xj_tick);
            o.tick(self.c_tick);
        }
        o.f(self.late_us);
        o.u(self.flags as u64);
        o.f(self.po_energy_j);
        for v in self.f {
            o.f(v);
        }
        o.f(self.alpha_ns_per_m);
        o.f(self.tdpa_w_j);
        o.0
    }

    /// Parses fields in [`user_header`] order. The per-axis tick columns repeat one
    /// value per row; the x axis's copy is used.
    pub fn parse(fields: &[&str]) -> Result<UserRow, String> {
        let mut i = In::new(fields, USER_COLUMNS)?;
        let mut r = UserRow {
            tick: i.u()?,
            t_s: i.f()?,
            ..Default::default()
        };
        for a in 0..3 {
            for v in [&mut r.r, &mut r.x, &mut r.o, &mut r.y, &mut r.c] {
                v[a] = i.f()?;
            }
            let (xj, c) = (i.tick()?, i.tick()?);
            if a == 0 {
                r.xj_tick = xj;
                r.c_tick = c;
            }
        }
        r.late_us = i.f()?;
        r.flags = u32::try_from(i.u()?).map_err(|_| "flags out of range".to_string())?;
        r.po_energy_j = i.f()?;
        for a in 0..3 {
            r.f[a] = i.f()?;
        }
        r.alpha_ns_per_m = i.f()?;
        r.tdpa_w_j = i.f()?;
        Ok(r)
    }
}

impl ServerRow {
    /// The row as CSV fields, in [`server_header`] order.
    pub fn fields(&self) -> Vec<String> {
        let mut o = Out(Vec::with_capacity(SERVER_COLUMNS));
        o.u(self.tick);
        o.f(self.t_s);
        for a in 0..3 {
            for v in [self.y1[a], self.y2[a], self.v[a], self.c1[a]] {
                o.f(v);
            }
            o.tick(self.y1_tick);
            o.tick(self.y2_tick);
        }
        o.u(self.flags as u64);
        o.0
    }

    /// Parses fields in [`server_header`] order (tick columns: the x axis's copy).
    pub fn parse(fields: &[&str]) -> Result<ServerRow, String> {
        let mut i = In::new(fields, SERVER_COLUMNS)?;
        let mut r = ServerRow {
            tick: i.u()?,
            t_s: i.f()?,
            ..Default::default()
        };
        for a in 0..3 {
            for v in [&mut r.y1, &mut r.y2, &mut r.v, &mut r.c1] {
                v[a] = i.f()?;
            }
            let (y1, y2) = (i.tick()?, i.tick()?);
            if a == 0 {
                r.y1_tick = y1;
                r.y2_tick = y2;
            }
        }
        r.flags = u32::try_from(i.u()?).map_err(|_| "flags out of range".to_string())?;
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
            po_energy_j: -0.0645,
            f: [0.5, -8.5, 1e-300],
            alpha_ns_per_m: 12.25,
            tdpa_w_j: -1e-9,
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
