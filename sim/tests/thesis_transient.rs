//! Golden tests against the thesis's Tables 5-1..5-5 and 4-1..4-5. Each test prints
//! the thesis value beside ours. `cargo test --release -p sim --test thesis_transient
//! markdown -- --nocapture` prints the comparison tables of `docs/transient.md`.

use sim::netloop::simulate;
use sim::stability::Verdict;
use sim::transient::figures::{figures_5, FIGURES};
use sim::transient::metrics::Unavailable;
use sim::transient::tables::{
    table_5_1, table_5_2, tables_4, tables_5, thesis_config, Agreement, Cell, Ours, TransientRow,
    MP_REL_TOL, THESIS_PERIOD_S, THESIS_STEP_TIME_S, TIME_REL_TOL,
};
use sim::transient::thesis_data::TABLE_5_1;

fn cell<'a>(r: &'a TransientRow, column: &str) -> &'a Cell {
    r.cells.iter().find(|c| c.column == column).unwrap()
}

/// Golden test: the Mp column of Table 5-1. Tolerance MP_REL_TOL = 1e-3 relative: the
/// thesis's Simulink model integrates the continuous plant with a variable-step
/// solver (default relative tolerance 1e-3) and prints 4-5 digits. The "-" entries
/// (k = 1, 5) are checked against an independent computation: the offline
/// simulator's server rows never exceed the final value 1 N.
#[test]
fn table_5_1_mp_column() {
    let t = table_5_1().unwrap();
    let mut worst: f64 = 0.0;
    for (r, p) in t.rows.iter().zip(TABLE_5_1.iter()) {
        let c = cell(r, "Mp");
        match p.mp {
            Some(thesis) => {
                let ours = c.ours.value().unwrap();
                let rel = (ours - thesis).abs() / thesis;
                worst = worst.max(rel);
                println!(
                    "k = {:>4}: Mp thesis {thesis:.4} N, ours {ours:.6} N, rel {rel:.1e}",
                    p.k
                );
                assert!(rel <= MP_REL_TOL, "k = {}: {ours} vs {thesis}", p.k);
                assert_eq!(c.agrees, Some(true));
            }
            None => {
                println!("k = {:>4}: Mp thesis '-', ours {:?}", p.k, r.metrics.peak);
                assert!(matches!(
                    r.metrics.peak,
                    Err(Unavailable::NoOvershoot { .. })
                ));
                let cfg = thesis_config(p.k, p.b, p.ke, p.be);
                let ticks = (r.record_end_s / cfg.period_s).round() as u64 + 1;
                let tr = simulate(&cfg, ticks).unwrap();
                let max = tr.server.iter().map(|s| s.c1[0]).fold(f64::MIN, f64::max);
                assert!(max <= 1.0 + 1e-9, "k = {}: max C1 = {max}", p.k);
            }
        }
    }
    println!("worst relative Mp error: {worst:.1e}");
}

/// The step is at t = 1 s on the thesis's clock: wherever Mp agrees, the printed tp
/// minus 1 s is exactly our peak time (a whole number of 0.01 s ticks), except k = 30,
/// whose printed 1.25 s falls on a trough of C1 (the same peak is printed at 1.28 s
/// for k = 35, 40, 43).
#[test]
fn step_at_one_second_reading() {
    for r in &table_5_1().unwrap().rows {
        let tp = cell(r, "tp");
        let (Some(printed), Some(ours)) = (tp.thesis_printed, tp.ours.value()) else {
            continue;
        };
        println!(
            "k = {:>4}: tp printed {printed} s, ours {ours:.2} s after the step",
            r.config.k_n_per_m
        );
        if r.config.k_n_per_m == 30.0 {
            assert!((ours - 0.28).abs() < 1e-9);
            assert!(tp.note.as_deref().unwrap().contains("not a peak"));
        } else {
            assert!((printed - THESIS_STEP_TIME_S - ours).abs() < 1e-9);
        }
    }
}

/// Table 5-2's printed tp for k = 0.01, 0.005, 0.001 precede the printed t_r: not a
/// possible peak time. Ours are checked for the same consistency instead.
#[test]
fn table_5_2_tp_inconsistency_and_our_consistency() {
    for r in &table_5_2().unwrap().rows {
        let tp = cell(r, "tp");
        let tr = cell(r, "t_r");
        if let (Some(a), Some(b)) = (tp.thesis_printed, tr.thesis_printed) {
            println!(
                "k = {}: printed tp {a} < printed t_r {b}; ours tp {:?}, t(90 %) {:?}",
                r.config.k_n_per_m,
                tp.ours.value(),
                tr.ours.value()
            );
            assert!(a < b);
            assert!(r.notes.iter().any(|n| n.contains("precedes its own t_r")));
            assert!(tp.ours.value().unwrap() >= tr.ours.value().unwrap());
        }
    }
}

/// Whole-table invariants: every loop of Tables 5-1..5-4 is stable with e(∞) = 0 and
/// t_r (90 %) agrees everywhere within one sample or 4 %; t_d is never derived.
#[test]
fn tables_5_structure() {
    for t in tables_5().unwrap() {
        for r in &t.rows {
            let ke0 = r.config.ke_n_per_m == 0.0;
            assert_eq!(
                r.verdict,
                if ke0 {
                    Verdict::Marginal
                } else {
                    Verdict::Stable
                }
            );
            if !ke0 {
                assert!((r.metrics.final_value - 1.0).abs() < 1e-12);
            }
            assert!(matches!(cell(r, "t_d").ours, Ours::NotDerivable { .. }));
            let tr = cell(r, "t_r");
            let (o, th) = (tr.ours.value().unwrap(), tr.thesis_comparable.unwrap());
            assert!((o - th).abs() <= 0.01 + 1e-9 || (o - th).abs() <= 0.04 * th);
            // Mp agrees wherever it is printed.
            let mp = cell(r, "Mp");
            if mp.thesis_printed.is_some() {
                assert_eq!(mp.agrees, Some(true), "{} k={}", t.id, r.config.k_n_per_m);
            }
        }
    }
}

/// The thesis never defines t_delay. The reading "first sample at or above 0.1 % of
/// the final value" reproduces all 25 printed values, so the t_delay column shows it
/// (and agrees exactly in every row); the classical 50 % time, column t_50, matches
/// only 2 printed values, so that reading would not reproduce the table.
#[test]
fn printed_t_delay_is_the_first_sample_above_0p1_percent() {
    let (mut n, mut t50_matches) = (0, 0);
    for t in tables_5().unwrap() {
        for r in &t.rows {
            let td = cell(r, "t_delay");
            let printed = td.thesis_printed.unwrap();
            let onset = r.onset_0p1pct_s.unwrap() + THESIS_STEP_TIME_S;
            assert!(
                (printed - onset).abs() < 1e-9,
                "{} k={}: {printed} vs {onset}",
                t.id,
                r.config.k_n_per_m
            );
            assert!(td.abs_error.unwrap().abs() < 1e-9);
            assert_eq!(td.agreement, Agreement::Agrees);
            let t50 = cell(r, "t_50");
            assert_eq!(t50.thesis_printed, None);
            assert_eq!(t50.agreement, Agreement::NotCompared);
            if (t50.ours_thesis_clock.unwrap() - printed).abs() < 1e-9 {
                t50_matches += 1;
            }
            n += 1;
        }
    }
    assert_eq!(n, 25);
    assert_eq!(
        t50_matches, 2,
        "the 50 % time matches 2 printed t_delay values"
    );
}

/// The index must not call a relative error of 1.0 "agrees": a time that agrees only
/// by the one-sample tolerance is `WithinOneSample`; with the tolerance check replaced
/// by a constant, one of these fails.
#[test]
fn one_sample_apart_is_not_plain_agreement() {
    let mut kinds = std::collections::BTreeMap::new();
    for t in tables_5().unwrap() {
        for r in &t.rows {
            for c in &r.cells {
                *kinds.entry(format!("{:?}", c.agreement)).or_insert(0) += 1;
                match c.agreement {
                    Agreement::Agrees if c.unit == "s" => assert!(
                        c.abs_error.unwrap().abs() <= 1e-9
                            || c.rel_error.is_none_or(|e| e <= TIME_REL_TOL),
                        "{} k={} {}: {c:?}",
                        t.id,
                        r.config.k_n_per_m,
                        c.column
                    ),
                    Agreement::Agrees => assert_eq!(c.agrees, Some(true)),
                    Agreement::WithinOneSample => {
                        assert_eq!(c.agrees, Some(true));
                        assert!(c.rel_error.unwrap() > TIME_REL_TOL, "{c:?}");
                        assert!(c.abs_error.unwrap().abs() <= THESIS_PERIOD_S + 1e-9);
                    }
                    Agreement::Differs => assert_eq!(c.agrees, Some(false)),
                    Agreement::NotCompared => assert_eq!(c.agrees, None),
                }
            }
        }
    }
    println!("Tables 5-x cells by agreement: {kinds:?}");
    assert!(
        kinds.contains_key("Agrees") && kinds.contains_key("Differs"),
        "{kinds:?}"
    );
}

/// Tables 4-x: the pairs are Jury-stable except Table 4-5's Ke = 0 (marginal); the
/// printed e_ss is 1/k_v of the printed k_v in most rows (the thesis's internal
/// consistency), and our loop's ramp error held per tick is 1/(4 k Ke Ks g) > 0, unlike
/// the printed; under the continuous ramp of (4-58) no row has a finite e_ss: C1's
/// slope DC(∞) is G_p(0)/g = 1.0022185 wherever Ke > 0 and it settles within the
/// record (all but the two slowest rows), and below 1 for the marginal Ke = 0.
#[test]
fn tables_4_verdicts_and_consistency() {
    let (mut n, mut consistent, mut settled) = (0, 0, 0);
    let p = sim::netloop::charpoly::discrete_plant(
        &sim::plant::PlantSpec::Thesis(sim::plant::Axis::X),
        sim::plant::Axis::X,
        0.01,
    )
    .unwrap();
    let gp0_over_g = (22.53 / 304.0) / (0.01 * p.num.eval(1.0) / p.den.eval(1.0));
    for t in tables_4().unwrap() {
        for r in &t.rows {
            n += 1;
            let marginal = r.config.ke_n_per_m == 0.0;
            assert_eq!(
                r.verdict_agrees, !marginal,
                "{} k={}",
                t.id, r.config.k_n_per_m
            );
            assert!(matches!(r.kv_ours, Ours::NotDerivable { .. }));
            assert!(matches!(r.e_ss_ours, Ours::NotDerivable { .. }));
            match r.ramp_error_our_loop_n.value() {
                Some(e) => assert!(e > 0.0 && !marginal),
                None => assert!(marginal),
            }
            assert_eq!(r.ramp_error_continuous_n.value(), None);
            match r.ramp_dc_continuous {
                Some(dc) if !marginal => {
                    settled += 1;
                    assert!((dc - gp0_over_g).abs() < 1e-6, "{dc} vs {gp0_over_g}")
                }
                Some(dc) => assert!(dc < 1.0, "{dc}"),
                None => assert!(!marginal),
            }
            if r.e_ss_vs_printed_kv_rel.is_some_and(|x| x <= 0.005) {
                consistent += 1;
            }
        }
    }
    println!("printed e_ss = 1/k_v(printed) within 0.5 % in {consistent} of {n} rows");
    assert_eq!(n, 34);
    assert_eq!(consistent, 23);
    assert_eq!(
        settled, 26,
        "Ke > 0 rows whose continuous-ramp slope settled"
    );
}

#[test]
fn figures_carry_both_systems_on_the_thesis_clock() {
    let figs = figures_5().unwrap();
    assert_eq!(figs.len(), 19);
    for (f, s) in figs.iter().zip(FIGURES.iter()) {
        assert_eq!(f.id, s.id);
        assert_eq!(f.series.len(), 2);
        let (c1, c2) = (&f.series[0], &f.series[1]);
        assert_eq!(c1.t_s.len(), c1.values.len());
        assert_eq!(c1.t_s, c2.t_s);
        assert!((c1.t_s[100] - 1.0).abs() < 1e-12);
        assert!(c1.values[..=100].iter().all(|&v| v == 0.0));
        assert!(c1.values[101] > 0.0);
        assert!(c1.values.iter().zip(&c2.values).all(|(a, b)| *a == -*b));
    }
}

fn fmt_ours(c: &Cell) -> String {
    match (&c.ours, c.ours_thesis_clock) {
        (Ours::Value(_), Some(v)) if c.unit == "s" => format!("{v:.2}"),
        (Ours::Value(_), Some(v)) => format!("{v:.4}"),
        (Ours::NotDerivable { .. }, _) => "n.d.".into(),
        _ => "-".into(),
    }
}

/// Prints the comparison tables (markdown) used in docs/transient.md.
#[test]
fn markdown() {
    for t in tables_5().unwrap() {
        println!("\n**Table {}** — {} (ours / thesis; times on the thesis clock, relative errors on times after the step)\n", t.id, t.title);
        let cols: Vec<&str> = t.rows[0].cells.iter().map(|c| c.column).collect();
        println!("| k | b | Ke | be | {} |", cols.join(" | "));
        println!("|{}", "---|".repeat(4 + cols.len()));
        for r in &t.rows {
            let cells: Vec<String> = r
                .cells
                .iter()
                .map(|c| {
                    let th = c.thesis_printed.map_or("-".into(), |v| format!("{v}"));
                    let rel = c.rel_error.map_or(String::new(), |e| match c.column {
                        "Mp" => format!(" ({:.3} %)", 100.0 * e),
                        _ => format!(" ({:.1} %)", 100.0 * e),
                    });
                    if c.column == "t_d" {
                        format!("n.d. / {th}")
                    } else {
                        format!("{} / {th}{rel}", fmt_ours(c))
                    }
                })
                .collect();
            println!(
                "| {} | {} | {} | {} | {} |",
                r.config.k_n_per_m,
                r.config.b_n_s_per_m,
                r.config.ke_n_per_m,
                r.config.be_n_s_per_m,
                cells.join(" | ")
            );
        }
    }
    println!("\n**Tables 4-x**\n");
    println!("| table | k | b | Ke | be | our verdict (ρ) | k_v printed → value | e_ss printed | 1/k_v | e_ss, R held per tick (N) | continuous ramp: DC(∞) |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for t in tables_4().unwrap() {
        for r in &t.rows {
            println!(
                "| {} | {} | {} | {} | {} | {} ({:.7}) | {} → {} | {} | {} | {} | {} |",
                t.id,
                r.config.k_n_per_m,
                r.config.b_n_s_per_m,
                r.config.ke_n_per_m,
                r.config.be_n_s_per_m,
                r.verdict,
                r.max_root_modulus,
                r.kv_printed,
                r.kv_printed_value.map_or("-".into(), |v| format!("{v:.5}")),
                r.e_ss_printed_n,
                r.e_ss_from_printed_kv_n
                    .map_or("-".into(), |v| format!("{v:.5}")),
                r.ramp_error_our_loop_n
                    .value()
                    .map_or("diverges".into(), |v| format!("{v:.5}")),
                r.ramp_dc_continuous
                    .map_or("does not settle".into(), |v| format!("{v:.7}")),
            );
        }
    }
}
