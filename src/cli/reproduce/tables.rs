//! The tables: chapter 2 TFs, (4-51), Tables 3-1..3-3 (and the passivity bounds),
//! 4-1..4-5 and 5-1..5-5, as Markdown (in the index) and JSON (in `tables/`).

use super::Section;
use anyhow::Result;
use sim::passivity::{thesis_region_rows, thesis_tables, TwoPortOptions};
use sim::plant::Axis;
use sim::transient::tables::{tables_4, tables_5, Agreement, Ours};
use std::path::Path;

fn num(v: Option<f64>) -> String {
    match v {
        Some(0.0) => "0".into(),
        Some(x) if x.abs() >= 1e4 || x.abs() < 1e-3 => format!("{x:.4e}"),
        Some(x) => format!("{x:.6}"),
        None => "–".into(),
    }
}

fn rel(v: Option<f64>) -> String {
    v.map_or("–".into(), |r| format!("{r:.1e}"))
}

fn ours(o: &Ours) -> String {
    match o {
        Ours::Value(v) => num(Some(*v)),
        Ours::Unavailable { reason } => format!("– ({reason})"),
        Ours::NotDerivable { reason } => format!("not derivable ({reason})"),
    }
}

fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

fn json(dir: &Path, name: &str, v: &impl serde::Serialize) -> Result<()> {
    std::fs::write(dir.join(name), serde_json::to_string_pretty(v)?)?;
    Ok(())
}

fn poly_s(p: &sim::lti::Poly) -> String {
    let d = p.descending();
    let n = d.len();
    d.iter()
        .enumerate()
        .filter(|(_, c)| **c != 0.0)
        .map(|(i, c)| match n - 1 - i {
            0 => format!("{c:.6}"),
            1 => format!("{c:.6} s"),
            e => format!("{c:.6} s^{e}"),
        })
        .collect::<Vec<_>>()
        .join(" + ")
}

fn tf_s(t: &sim::lti::Tf) -> String {
    format!("({}) / ({})", poly_s(&t.num), poly_s(&t.den))
}

fn chapter2() -> Section {
    use sim::phantom::transfer::{compare_tf, derived_velocity_tf, thesis_velocity_tf};
    let mut body = vec![
        "Printed per-axis velocity/force TFs (2-98, 2-100, 2-102) against the TFs derived \
         from the chapter-2 parameters (`docs/model-ch2.md` has every intermediate number)."
            .to_string(),
        String::new(),
        "| axis | thesis TF (printed) | derived TF | max rel. frequency-response error | max rel. pole error | note |".into(),
        "|---|---|---|---|---|---|".into(),
    ];
    for a in [Axis::X, Axis::Y, Axis::Z] {
        let t = thesis_velocity_tf(a);
        let d = derived_velocity_tf(a);
        let c = compare_tf(&d, &t);
        body.push(format!(
            "| {a:?} | {} | {} | {:.2e} | {:.2e} | {} |",
            cell(&tf_s(&t)),
            cell(&tf_s(&d)),
            c.max_rel_freq_error,
            c.max_rel_pole_error,
            if c.max_rel_freq_error < 0.05 {
                "agree"
            } else {
                "differ: see docs/model-ch2.md for the reading of each parameter"
            }
        ));
    }
    Section {
        title: "Chapter 2: device transfer functions".into(),
        body,
    }
}

fn eq_4_51() -> Result<Section> {
    use sim::netloop::charpoly::char_poly_symmetric;
    use sim::netloop::thesis_printed::eq_4_51;
    let mut body = vec![
        "(4-51), spring VE, thesis x plant, T = 0.01 s, d = 1, leading coefficient 2; ours \
         from `sim::netloop::charpoly` (ZOH plant, the per-tick loop)."
            .to_string(),
        String::new(),
        "| Ke | be | k | power | thesis | ours | rel. error |".into(),
        "|---|---|---|---|---|---|---|".into(),
    ];
    for (ke, be, k) in [(1.0, 17.0, 1.0), (1.0, 14.8, 30.0), (322.0, 0.0, 1.0)] {
        let cfg = sim::netloop::LoopConfig::symmetric(
            sim::plant::PlantSpec::Thesis(Axis::X),
            0.01,
            1,
            ke,
            be,
            k,
            0.0,
            1.0,
        );
        let p = char_poly_symmetric(&cfg, Axis::X)?.descending();
        let t = eq_4_51(ke, be, k, 1.0);
        let scale = t.iter().map(|c| c.abs()).fold(0.0, f64::max);
        for (i, (o, th)) in p.iter().zip(t.iter()).enumerate() {
            body.push(format!(
                "| {ke} | {be} | {k} | z^{} | {th:.10} | {o:.10} | {:.1e} |",
                p.len() - 1 - i,
                (o - th).abs() / scale
            ));
        }
    }
    Ok(Section {
        title: "Equation (4-51): the closed-loop polynomial".into(),
        body,
    })
}

fn tables_3(dir: &Path) -> Result<Section> {
    let opts = TwoPortOptions::THESIS;
    let rows = thesis_tables(&opts)?;
    let bounds = thesis_region_rows(&opts)?;
    json(dir, "tables_3.json", &rows)?;
    json(dir, "passivity_bounds.json", &bounds)?;
    let mut body = vec![
        "Backward-rectangular HD, thesis frequency grid 0..2π step 0.1π (`docs/passivity.md`)."
            .to_string(),
        String::new(),
        "| table | axis | quantity | thesis | ours | rel. error | fine grid | note |".into(),
        "|---|---|---|---|---|---|---|---|".into(),
    ];
    for r in &rows {
        body.push(format!(
            "| {} | {:?} | {} | {} | {} | {} | {} | {} |",
            r.table,
            r.axis,
            r.quantity,
            num(Some(r.thesis)),
            num(Some(r.ours)),
            rel(r.rel_error),
            num(Some(r.ours_fine)),
            cell(&r.note)
        ));
    }
    body.push(String::new());
    body.push(
        "Region bounds of (3-37): the thesis's text values, ours on its grid, and ours on \
         a fine grid that samples ω down to 1e-6 rad/sample. **The fine grid is right**: \
         a grid only tests the frequencies it samples, so every grid's region contains \
         the true one, and the coarse grid never samples ω < 0.1π."
            .into(),
    );
    body.push(String::new());
    body.push(
        "| axis | quantity | thesis | ours (thesis grid) | rel. error | ours (fine grid) | note |"
            .into(),
    );
    body.push("|---|---|---|---|---|---|---|".into());
    for r in &bounds {
        body.push(format!(
            "| {:?} | {} | {} | {} | {} | {} | {} |",
            r.axis,
            r.quantity,
            num(r.thesis),
            num(r.ours_coarse),
            rel(r.rel_error_coarse),
            num(r.ours_fine),
            cell(&r.note)
        ));
    }
    Ok(Section {
        title: "Tables 3-1..3-3: passivity of the haptic interface".into(),
        body,
    })
}

fn tables_4_md(dir: &Path) -> Result<Section> {
    let t = tables_4()?;
    json(dir, "tables_4.json", &t)?;
    let mut body = vec![
        "The (Ke, be) pairs are the thesis's; the verdict is our Jury test. k_v and \
         e_ss(∞) cannot be derived from the text (`docs/transient.md`); the printed \
         values are shown with the thesis's own consistency (e_ss against 1/k_v of its \
         printed formula) and our loop's ramp error under both readings of the ramp, \
         labelled: **R held per tick** (the staircase every networked run applies; \
         its e_ss is finite, 1/(4 k Ke Ks g)) and **continuous ramp** (R linear across \
         each tick, the input (4-58) was computed for: the simulated C1 is (4-58)'s \
         N1/D1 to 1e-5 once two exponent typos are corrected, \
         `sim/tests/continuous_ramp.rs`). Under the continuous ramp C1 rises at \
         DC(∞) = G_p(0)/g = 1.0022185 times R1's slope wherever Ke > 0, so R1 − C1 \
         drifts and (4-62)'s e_ss is infinite; the DC(∞) column is (4-61)'s quantity."
            .to_string(),
        format!(
            "(4-58) as printed, typos corrected, Ke = 1, be = 17: DC(∞) = {:.6} \
             (its quartic's rounded constants leave a 2.2e-8 residue against 5.6e-5·Ke).",
            sim::netloop::thesis_printed::eq_4_58_dc(1.0, 17.0)
        ),
        String::new(),
        "| table | k | b | Ke | be | verdict (ours / thesis) | ρ | C1ss (N) | printed k_v | printed e_ss | 1/k_v printed | rel. | e_ss, R held per tick (N) | e_ss, continuous ramp (N) | DC(∞), continuous ramp | notes |".into(),
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|".into(),
    ];
    for tab in &t {
        for r in &tab.rows {
            body.push(format!(
                "| {} | {} | {} | {} | {} | {} / {} | {:.6} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                r.table,
                r.config.k_n_per_m,
                r.config.b_n_s_per_m,
                r.config.ke_n_per_m,
                r.config.be_n_s_per_m,
                r.verdict,
                r.thesis_verdict,
                r.max_root_modulus,
                num(r.c1_step_steady_state_n),
                cell(r.kv_printed),
                num(Some(r.e_ss_printed_n)),
                num(r.e_ss_from_printed_kv_n),
                rel(r.e_ss_vs_printed_kv_rel),
                ours(&r.ramp_error_our_loop_n),
                cell(&ours(&r.ramp_error_continuous_n)),
                r.ramp_dc_continuous
                    .map_or("– (does not settle within the record)".into(), |v| format!("{v:.7}")),
                cell(&r.notes.join("; "))
            ));
        }
    }
    Ok(Section {
        title: "Tables 4-1..4-5: couplings, verdicts and steady state".into(),
        body,
    })
}

fn tables_5_md(dir: &Path) -> Result<Section> {
    let t = tables_5()?;
    json(dir, "tables_5.json", &t)?;
    let mut body = vec![
        "Response of system 1 = C1 (N); the thesis's Simulink step is at t = 1 s, so \
         times are shown on its clock; errors are relative on time after the step \
         (`docs/transient.md` for every definition)."
            .to_string(),
        String::new(),
        "| table | k | b | Ke | be | column | ours | thesis | rel. error | agrees | note |".into(),
        "|---|---|---|---|---|---|---|---|---|---|---|".into(),
    ];
    for tab in &t {
        for r in &tab.rows {
            for c in &r.cells {
                let o = match (&c.ours, c.ours_thesis_clock) {
                    (_, Some(v)) => num(Some(v)),
                    (o, None) => ours(o),
                };
                body.push(format!(
                    "| {} | {} | {} | {} | {} | {} ({}) | {} | {} | {} | {} | {} |",
                    r.table,
                    r.config.k_n_per_m,
                    r.config.b_n_s_per_m,
                    r.config.ke_n_per_m,
                    r.config.be_n_s_per_m,
                    c.column,
                    c.unit,
                    o,
                    num(c.thesis_printed),
                    rel(c.rel_error),
                    // A one-sample tolerance with a relative error above 1 % (0.02 s
                    // against 0.01 s is 1.0) is not printed as plain agreement.
                    match c.agreement {
                        Agreement::Agrees => "yes",
                        Agreement::WithinOneSample => "one sample apart",
                        Agreement::Differs => "**no**",
                        Agreement::NotCompared => "–",
                    },
                    cell(c.note.as_deref().unwrap_or(""))
                ));
            }
        }
    }
    Ok(Section {
        title: "Tables 5-1..5-5: transient response".into(),
        body,
    })
}

/// Every table section, with JSON files in `dir`.
pub(crate) fn all(dir: &Path) -> Result<Vec<Section>> {
    Ok(vec![
        chapter2(),
        tables_3(dir)?,
        eq_4_51()?,
        tables_4_md(dir)?,
        tables_5_md(dir)?,
    ])
}
