//! Per-tick records of a run, shared by the offline simulator, the networked client
//! and server, and the checker. Formatting and parsing of the CSV columns live here
//! (pure string work); the shells do the file I/O.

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
/// User row (wave scheme): the partner's sample at this tick was not newer than the
/// last one whose waves were applied (a playout miss, a loss, a held relay), so zero
/// waves were applied ([`super::scheme::wave::WaveIntake`]: each sample's waves at
/// most once, which keeps the channel passive).
pub const FLAG_WAVE_ZERO: u32 = 1 << 14;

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
    /// for the other schemes; column `tdpa_w_j`; see [`super::scheme::tdpa`]).
    pub tdpa_w_j: f64,
    /// The wave scheme's drift correction δ_u added to the forward wave this user's
    /// receiving end applied, √W per axis (0 with no miss, and for the other
    /// schemes; columns `wave_du_x`, ...; see [`super::scheme::wave_drift`]).
    pub wave_du: [f64; 3],
    /// The drift correction δ_v added to the return wave this user's sending end
    /// applied, √W per axis (columns `wave_dv_x`, ...).
    pub wave_dv: [f64; 3],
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
    /// User 1's velocity `X_1` the server relayed to user 2 in this VE tick's
    /// downlink, m/s (0 when nothing was relayed: no sample yet, or the downlink was
    /// withheld; columns `X1_x`, ...).
    pub x1: [f64; 3],
    /// User 2's velocity `X_2` relayed to user 1 in this VE tick's downlink, m/s.
    pub x2: [f64; 3],
    /// Client tick of the `X_1` relayed (None: nothing relayed; columns
    /// `x1_tick_x`, ...).
    pub x1_tick: Option<u64>,
    /// Client tick of the `X_2` relayed.
    pub x2_tick: Option<u64>,
}

mod columns;
pub use columns::{AxisSet, ColumnError, Columns, Layout, Record, Slot, ALL_AXES};

/// Columns of `user1.csv` / `user2.csv`: `tick, t_s`, per active axis `R, X, O, Y,
/// C, xj_tick, c_tick` (suffixed `_x`, `_y`, `_z`), `late_us, flags, po_energy_j`,
/// `F` per active axis, then `alpha_ns_per_m, tdpa_w_j` (TDPA), then per active axis
/// `wave_du, wave_dv` (the wave scheme's drift correction); the last two groups read
/// as 0 from a file that has no such columns.
pub const USER_LAYOUT: Layout = Layout {
    head: &["tick", "t_s"],
    group: &["R", "X", "O", "Y", "C", "xj_tick", "c_tick"],
    tail: &["late_us", "flags", "po_energy_j"],
    tail_axis: &["F"],
    extra: &["alpha_ns_per_m", "tdpa_w_j"],
    extra_axis: &["wave_du", "wave_dv"],
};

/// Columns of `server.csv`: `tick, t_s`, per active axis `Y1, Y2, V, C1, y1_tick,
/// y2_tick`, then `flags`, then per active axis the relayed velocities `X1, X2,
/// x1_tick, x2_tick` (read as 0 and none from a file that has no such columns).
pub const SERVER_LAYOUT: Layout = Layout {
    head: &["tick", "t_s"],
    group: &["Y1", "Y2", "V", "C1", "y1_tick", "y2_tick"],
    tail: &["flags"],
    tail_axis: &[],
    extra: &[],
    extra_axis: &["X1", "X2", "x1_tick", "x2_tick"],
};

/// Column names of `user1.csv` / `user2.csv` for a run with active `axes`.
pub fn user_header(axes: AxisSet) -> Vec<String> {
    USER_LAYOUT.header(axes)
}

/// Column names of `server.csv` for a run with active `axes`.
pub fn server_header(axes: AxisSet) -> Vec<String> {
    SERVER_LAYOUT.header(axes)
}

/// A row of a recording: written with the columns of the active axes only, read
/// back by header name ([`Layout::find`]).
pub trait RecordRow: Sized {
    /// The row's column layout.
    const LAYOUT: Layout;

    /// The row as CSV fields, in `LAYOUT.header(axes)` order.
    fn fields(&self, axes: AxisSet) -> Vec<String>;

    /// The row from one record; per-axis values of axes not read are 0.
    fn from_record(r: &Record<'_>) -> Result<Self, String>;

    /// Column names for a run with active `axes`.
    fn header(axes: AxisSet) -> Vec<String> {
        Self::LAYOUT.header(axes)
    }

    /// Where this row's columns for the axes in `need` are in `header`.
    fn columns(header: &[&str], need: AxisSet) -> Result<Columns, ColumnError> {
        Self::LAYOUT.find(header, need)
    }

    /// Parses one record's fields through its file's columns.
    fn parse(cols: &Columns, fields: &[&str]) -> Result<Self, String> {
        Self::from_record(&cols.record(fields)?)
    }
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

fn active(axes: AxisSet) -> impl Iterator<Item = usize> {
    (0..3).filter(move |&a| axes[a])
}

fn flags(r: &Record<'_>, slot: Slot) -> Result<u32, String> {
    u32::try_from(r.u(slot)?).map_err(|_| "flags out of range".to_string())
}

impl RecordRow for UserRow {
    const LAYOUT: Layout = USER_LAYOUT;

    fn fields(&self, axes: AxisSet) -> Vec<String> {
        let mut o = Out(Vec::with_capacity(USER_LAYOUT.width(axes)));
        o.u(self.tick);
        o.f(self.t_s);
        for a in active(axes) {
            for v in [self.r[a], self.x[a], self.o[a], self.y[a], self.c[a]] {
                o.f(v);
            }
            o.tick(self.xj_tick);
            o.tick(self.c_tick);
        }
        o.f(self.late_us);
        o.u(self.flags as u64);
        o.f(self.po_energy_j);
        for a in active(axes) {
            o.f(self.f[a]);
        }
        o.f(self.alpha_ns_per_m);
        o.f(self.tdpa_w_j);
        for a in active(axes) {
            o.f(self.wave_du[a]);
            o.f(self.wave_dv[a]);
        }
        o.0
    }

    /// The per-axis tick columns repeat one value per row; the first read axis's
    /// copy is used.
    fn from_record(r: &Record<'_>) -> Result<UserRow, String> {
        let a0 = r.first_axis();
        let mut row = UserRow {
            tick: r.u(Slot::Head(0))?,
            t_s: r.f(Slot::Head(1))?,
            xj_tick: r.tick(Slot::Group(a0, 5))?,
            c_tick: r.tick(Slot::Group(a0, 6))?,
            late_us: r.f(Slot::Tail(0))?,
            flags: flags(r, Slot::Tail(1))?,
            po_energy_j: r.f(Slot::Tail(2))?,
            alpha_ns_per_m: r.f(Slot::Extra(0))?,
            tdpa_w_j: r.f(Slot::Extra(1))?,
            ..Default::default()
        };
        for a in 0..3 {
            for (i, v) in [&mut row.r, &mut row.x, &mut row.o, &mut row.y, &mut row.c]
                .into_iter()
                .enumerate()
            {
                v[a] = r.f(Slot::Group(a, i))?;
            }
            row.f[a] = r.f(Slot::TailAxis(a, 0))?;
            row.wave_du[a] = r.f(Slot::ExtraAxis(a, 0))?;
            row.wave_dv[a] = r.f(Slot::ExtraAxis(a, 1))?;
        }
        Ok(row)
    }
}

impl RecordRow for ServerRow {
    const LAYOUT: Layout = SERVER_LAYOUT;

    fn fields(&self, axes: AxisSet) -> Vec<String> {
        let mut o = Out(Vec::with_capacity(SERVER_LAYOUT.width(axes)));
        o.u(self.tick);
        o.f(self.t_s);
        for a in active(axes) {
            for v in [self.y1[a], self.y2[a], self.v[a], self.c1[a]] {
                o.f(v);
            }
            o.tick(self.y1_tick);
            o.tick(self.y2_tick);
        }
        o.u(self.flags as u64);
        for a in active(axes) {
            o.f(self.x1[a]);
            o.f(self.x2[a]);
            o.tick(self.x1_tick);
            o.tick(self.x2_tick);
        }
        o.0
    }

    /// Tick columns: the first read axis's copy.
    fn from_record(r: &Record<'_>) -> Result<ServerRow, String> {
        let a0 = r.first_axis();
        let mut row = ServerRow {
            tick: r.u(Slot::Head(0))?,
            t_s: r.f(Slot::Head(1))?,
            y1_tick: r.tick(Slot::Group(a0, 4))?,
            y2_tick: r.tick(Slot::Group(a0, 5))?,
            flags: flags(r, Slot::Tail(0))?,
            x1_tick: r.tick(Slot::ExtraAxis(a0, 2))?,
            x2_tick: r.tick(Slot::ExtraAxis(a0, 3))?,
            ..Default::default()
        };
        for a in 0..3 {
            for (i, v) in [&mut row.y1, &mut row.y2, &mut row.v, &mut row.c1]
                .into_iter()
                .enumerate()
            {
                v[a] = r.f(Slot::Group(a, i))?;
            }
            row.x1[a] = r.f(Slot::ExtraAxis(a, 0))?;
            row.x2[a] = r.f(Slot::ExtraAxis(a, 1))?;
        }
        Ok(row)
    }
}
#[cfg(test)]
mod tests {
    use super::*;

    const X_ONLY: AxisSet = [true, false, false];

    fn refs(v: &[String]) -> Vec<&str> {
        v.iter().map(String::as_str).collect()
    }

    /// Writes `row` for `write` axes and reads it back needing `need`.
    fn round_trip<R: RecordRow>(row: &R, write: AxisSet, need: AxisSet) -> Result<R, String> {
        let h = R::header(write);
        let cols = R::columns(&refs(&h), need).map_err(|e| e.to_string())?;
        let fields = row.fields(write);
        assert_eq!(fields.len(), h.len());
        R::parse(&cols, &refs(&fields))
    }

    fn user_row() -> UserRow {
        UserRow {
            tick: 7,
            t_s: 0.07,
            r: [1.0, 0.25, 0.0],
            x: [0.1 + 0.2, -1e-300, 0.0],
            o: [1.0 / 3.0, 0.0, 0.5],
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
            wave_du: [1e-5, -0.0, 2.0],
            wave_dv: [-3e-7, 0.5, 0.0],
        }
    }

    #[test]
    fn user_row_round_trips_bit_exactly_on_all_axes() {
        let row = user_row();
        assert_eq!(round_trip(&row, ALL_AXES, ALL_AXES).unwrap(), row);
    }

    #[test]
    fn an_x_only_header_has_no_y_or_z_columns() {
        for h in [user_header(X_ONLY), server_header(X_ONLY)] {
            assert!(h.iter().any(|c| c.ends_with("_x")), "{h:?}");
            assert!(
                !h.iter().any(|c| c.ends_with("_y") || c.ends_with("_z")),
                "{h:?}"
            );
        }
        assert_eq!(user_header(X_ONLY).len(), 2 + 7 + 3 + 1 + 2 + 2);
        assert_eq!(user_header(ALL_AXES).len(), 2 + 21 + 3 + 3 + 2 + 6);
        assert_eq!(server_header(X_ONLY).len(), 2 + 6 + 1 + 4);
        assert!(server_header(ALL_AXES).contains(&"x2_tick_z".to_string()));
        assert!(user_header(ALL_AXES).contains(&"F_z".to_string()));
    }

    /// x only: the x values round-trip, y and z read as 0 (they are not written).
    #[test]
    fn an_x_only_row_keeps_x_and_drops_the_rest() {
        let row = user_row();
        let back = round_trip(&row, X_ONLY, X_ONLY).unwrap();
        let mut want = row;
        for v in [
            &mut want.r,
            &mut want.x,
            &mut want.o,
            &mut want.y,
            &mut want.c,
        ] {
            v[1] = 0.0;
            v[2] = 0.0;
        }
        want.f = [0.5, 0.0, 0.0];
        want.wave_du = [1e-5, 0.0, 0.0];
        want.wave_dv = [-3e-7, 0.0, 0.0];
        assert_eq!(back, want);
        // An all-axes file read for an x-only run ignores y and z the same way.
        assert_eq!(round_trip(&row, ALL_AXES, X_ONLY).unwrap(), want);
    }

    /// The negative answer: a reader that needs y is refused an x-only file, with
    /// the missing column named.
    #[test]
    fn a_file_missing_a_needed_column_is_refused_by_name() {
        let e = round_trip(&user_row(), X_ONLY, ALL_AXES).unwrap_err();
        assert!(e.contains("`R_y`"), "{e}");
        let h = server_header(ALL_AXES);
        let h: Vec<&str> = refs(&h).into_iter().filter(|c| *c != "V_x").collect();
        let e = ServerRow::columns(&h, X_ONLY).unwrap_err();
        assert_eq!(e, ColumnError::Missing("V_x".into()));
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
            x1: [0.25, 0.0, 0.0],
            x2: [-1.0 / 3.0, 0.0, 0.0],
            x1_tick: Some(3),
            x2_tick: None,
        };
        assert_eq!(round_trip(&row, ALL_AXES, ALL_AXES).unwrap(), row);
        assert_eq!(round_trip(&row, X_ONLY, X_ONLY).unwrap(), row);
    }

    /// A `server.csv` from before the relayed-velocity columns reads, with X 0 and
    /// its ticks none; the same row with the columns keeps them.
    #[test]
    fn an_older_server_file_without_relayed_x_still_reads() {
        let row = ServerRow {
            tick: 4,
            t_s: 0.004,
            y1: [0.5, 0.0, 0.0],
            c1: [0.1, 0.0, 0.0],
            y1_tick: Some(4),
            y2_tick: Some(4),
            x1: [0.125, 0.0, 0.0],
            x2: [-0.5, 0.0, 0.0],
            x1_tick: Some(4),
            x2_tick: Some(3),
            ..Default::default()
        };
        let h = server_header(X_ONLY);
        let fields = row.fields(X_ONLY);
        // The old layout: the same columns without the last four.
        let old_h = refs(&h[..9]);
        assert_eq!(old_h.last(), Some(&"flags"));
        let cols = ServerRow::columns(&old_h, X_ONLY).unwrap();
        let back = ServerRow::parse(&cols, &refs(&fields[..9])).unwrap();
        let want = ServerRow {
            x1: [0.0; 3],
            x2: [0.0; 3],
            x1_tick: None,
            x2_tick: None,
            ..row
        };
        assert_eq!(back, want);
        assert_ne!(back, row);
        let cols = ServerRow::columns(&refs(&h), X_ONLY).unwrap();
        assert_eq!(ServerRow::parse(&cols, &refs(&fields)).unwrap(), row);
    }

    /// A user file from before the drift-correction columns reads, with δ 0; the
    /// same row with the columns keeps them.
    #[test]
    fn an_older_user_file_without_the_wave_correction_still_reads() {
        let row = user_row();
        let h = user_header(X_ONLY);
        let fields = row.fields(X_ONLY);
        let n = h.len() - 2;
        assert_eq!(h[n], "wave_du_x");
        let cols = UserRow::columns(&refs(&h[..n]), X_ONLY).unwrap();
        let back = UserRow::parse(&cols, &refs(&fields[..n])).unwrap();
        assert_eq!((back.wave_du, back.wave_dv), ([0.0; 3], [0.0; 3]));
        let cols = UserRow::columns(&refs(&h), X_ONLY).unwrap();
        let full = UserRow::parse(&cols, &refs(&fields)).unwrap();
        assert_eq!(full.wave_du[0], 1e-5);
        assert_eq!(full.wave_dv[0], -3e-7);
    }

    #[test]
    fn short_rows_are_errors() {
        let h = user_header(X_ONLY);
        let cols = UserRow::columns(&refs(&h), X_ONLY).unwrap();
        assert!(UserRow::parse(&cols, &["1", "2"]).is_err());
        let h = server_header(X_ONLY);
        let cols = ServerRow::columns(&refs(&h), X_ONLY).unwrap();
        assert!(ServerRow::parse(&cols, &["x"; 13]).is_err());
        assert!(ServerRow::parse(&cols, &["0"; 9]).is_err());
    }
}
