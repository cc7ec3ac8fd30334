//! Prints every number quoted in `docs/passivity.md`:
//! `cargo test --release -p sim passivity::report -- --nocapture`.

use super::admittance::{z_at, z_minus_1, HdDiscretization};
use super::colgate;
use super::grid::FrequencyGrid;
use super::immittance::{HoldModel, TwoPort, TwoPortOptions};
use super::low_frequency::low_frequency_slab;
use super::region::{region_map, RegionAxes, RegionBounds, Slab, Slabs};
use super::tables::{thesis_region_rows, thesis_tables};
use crate::plant::{Axis, PlantSpec};

fn opt(v: Option<f64>) -> String {
    v.map_or("—".into(), |x| format!("{x:.4}"))
}

fn sci(v: Option<f64>) -> String {
    v.map_or("—".into(), |x| format!("{x:.3e}"))
}

fn bounds_line(name: &str, b: &RegionBounds) {
    println!(
        "| {name} | {} | {} | {} | {} | {} |",
        opt(b.ke_max_n_per_m),
        opt(b.be_max_n_s_per_m),
        opt(b.be_max_at_ke0_n_s_per_m),
        sci(b.ke_max_binding_omega_rad_per_sample),
        sci(b.be_max_at_ke0_binding_omega_rad_per_sample),
    );
}

fn tp(plant: &PlantSpec, axis: Axis, o: TwoPortOptions) -> TwoPort {
    TwoPort::from_plant(plant, axis, o).unwrap()
}

#[test]
fn print_report() {
    let th = TwoPortOptions::THESIS;
    let coarse = FrequencyGrid::thesis_coarse();
    let fine = FrequencyGrid::fine();

    println!("\n## Tables 3-1..3-3\n");
    println!("| table | axis | quantity | thesis | ours (coarse) | abs err | rel err | ω | fine | ω fine |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for r in thesis_tables(&th).unwrap() {
        println!(
            "| {} | {:?} | {} | {} | {:.6} | {:.1e} | {} | {:.4} | {:.6e} | {:.3e} |",
            r.table,
            r.axis,
            r.quantity,
            r.thesis,
            r.ours,
            r.abs_error,
            r.rel_error.map_or("—".into(), |e| format!("{e:.2e}")),
            r.omega_rad_per_sample,
            r.ours_fine,
            r.omega_fine_rad_per_sample
        );
    }

    println!("\n## Bounds (thesis plants)\n");
    println!("| axis | quantity | thesis | coarse | (thesis−coarse)/thesis | fine | ω→0 limit | binding ω fine |");
    println!("|---|---|---|---|---|---|---|---|");
    for r in thesis_region_rows(&th).unwrap() {
        println!(
            "| {:?} | {} | {} | {} | {} | {} | {} | {} |",
            r.axis,
            r.quantity,
            opt(r.thesis),
            opt(r.ours_coarse),
            r.rel_error_coarse
                .map_or("—".into(), |e| format!("{:.2}%", 100.0 * e)),
            opt(r.ours_fine),
            opt(r.low_frequency_limit),
            sci(r.binding_omega_fine_rad_per_sample)
        );
    }

    println!("\n## Which frequencies matter (thesis plants)\n");
    println!("| axis / grid | Ke max | be max | be max @ Ke=0 | ω bind Ke | ω bind be@0 |");
    println!("|---|---|---|---|---|---|");
    let lin_all = FrequencyGrid::linear(0.0, std::f64::consts::PI, 2001).unwrap();
    let lin_hi = lin_all
        .at_or_above(0.1 * std::f64::consts::PI - 1e-12)
        .unwrap();
    let low = fine.at_or_above(0.0).unwrap();
    for axis in Axis::ALL {
        let t = tp(&PlantSpec::Thesis(axis), axis, th);
        for (name, g) in [
            ("coarse", &coarse),
            ("linear π/2000, ω ≥ 0.1π", &lin_hi),
            ("linear π/2000, all", &lin_all),
            ("fine", &low),
        ] {
            bounds_line(
                &format!("{axis:?} {name}"),
                &Slabs::new(&t, g).unwrap().bounds(),
            );
        }
    }

    println!("\n## Low-frequency limit |be − λ Ke| ≤ μ and Colgate–Schenkel\n");
    println!("| plant | k (N/m) | b (N·s/m) | λ (s) | μ = b + kT/2 | Colgate 2b/T | Colgate b |");
    println!("|---|---|---|---|---|---|---|");
    for spec in [
        "thesis-x",
        "thesis-y",
        "thesis-z",
        "derived-x",
        "derived-y",
        "derived-z",
    ] {
        let p = PlantSpec::parse(spec).unwrap();
        let tf = p.velocity_tf(Axis::X);
        let l = low_frequency_slab(&tf, &th).unwrap();
        let c = colgate::limits(l.damping_n_s_per_m, th.period_s).unwrap();
        println!(
            "| {spec} | {:.4} | {:.4} | {:.6} | {:.4} | {:.1} | {:.4} |",
            l.stiffness_n_per_m,
            l.damping_n_s_per_m,
            l.lambda_s,
            l.mu_n_s_per_m,
            c.max_stiffness_at_b0_n_per_m,
            c.max_damping_at_k0_n_s_per_m
        );
    }

    println!("\n## Derived plants (chapter-2 parameters)\n");
    println!("| axis / grid | Ke max | be max | be max @ Ke=0 | ω bind Ke | ω bind be@0 |");
    println!("|---|---|---|---|---|---|");
    for axis in Axis::ALL {
        let t = tp(&PlantSpec::Derived(axis), axis, th);
        for (name, g) in [("coarse", &coarse), ("fine", &fine)] {
            bounds_line(
                &format!("derived-{axis:?} {name}"),
                &Slabs::new(&t, g).unwrap().bounds(),
            );
        }
    }

    println!("\n## The chapter-4 coupling Ke = 1, be = 17 (x)\n");
    let tx = tp(&PlantSpec::Thesis(Axis::X), Axis::X, th);
    for (name, g) in [("coarse", &coarse), ("fine", &fine)] {
        let s = Slabs::new(&tx, g).unwrap();
        let u = s.utilization(1.0, 17.0).unwrap();
        let b = s.binding(1.0, 17.0).unwrap();
        let iv = s.be_interval(1.0).unwrap();
        println!(
            "{name}: utilization {u:.6} at ω = {:.3e}; be interval at Ke = 1: [{:.4}, {:.4}]",
            b.omega_rad_per_sample, iv.0, iv.1
        );
    }

    println!("\n## Printed sign of Im VC (3-44), i.e. VC → conj(VC)\n");
    for axis in Axis::ALL {
        let t = tp(&PlantSpec::Thesis(axis), axis, th);
        let mut s = Slabs::new(&t, &coarse).unwrap();
        s.slabs = s
            .slabs
            .iter()
            .map(|sl| {
                let w = sl.omega_rad_per_sample;
                let smp = t.sample(w).unwrap();
                let c = (z_at(w) * th.period_s / z_minus_1(w)).conj();
                let q = (smp.g11.re * smp.g22.re).sqrt();
                Slab {
                    beta: (smp.a * c).re / q,
                    ..*sl
                }
            })
            .collect();
        bounds_line(&format!("{axis:?} coarse, printed sign"), &s.bounds());
    }

    println!("\n## Other discretizations of HD (x, thesis plant)\n");
    for (name, o) in [
        ("backward + (3-23)", th),
        (
            "Tustin + (3-23)",
            TwoPortOptions {
                hd: HdDiscretization::Tustin,
                ..th
            },
        ),
        (
            "exact ZOH, no extra hold",
            TwoPortOptions {
                hd: HdDiscretization::Zoh,
                hold: HoldModel::Unity,
                ..th
            },
        ),
        (
            "exact ZOH + (3-23)",
            TwoPortOptions {
                hd: HdDiscretization::Zoh,
                ..th
            },
        ),
    ] {
        let t = tp(&PlantSpec::Thesis(Axis::X), Axis::X, o);
        for (gname, g) in [("coarse", &coarse), ("fine", &fine)] {
            let s = Slabs::new(&t, g).unwrap();
            let minre = g
                .omega_rad_per_sample
                .iter()
                .map(|&w| t.hd1().value(w).unwrap().re)
                .fold(f64::INFINITY, f64::min);
            print!(
                "{name} {gname}: min Re g11 = {minre:.3e}, (3-8) {}; ",
                s.passes_3_8
            );
            bounds_line("", &s.bounds());
        }
    }

    println!("\n## Delay and period (x, thesis plant, fine grid)\n");
    for (d, t_s) in [(0, 0.01), (1, 0.01), (2, 0.01), (5, 0.01), (1, 0.001)] {
        let o = TwoPortOptions {
            delay_ticks: d,
            ..TwoPortOptions::with_period(t_s)
        };
        let t = tp(&PlantSpec::Thesis(Axis::X), Axis::X, o);
        bounds_line(
            &format!("d = {d}, T = {t_s}"),
            &Slabs::new(&t, &fine).unwrap().bounds(),
        );
        bounds_line(
            &format!("d = {d}, T = {t_s} coarse"),
            &Slabs::new(&t, &coarse).unwrap().bounds(),
        );
    }

    println!("\n## Figure 3-6..3-8 maps: passing points on the thesis axes\n");
    for axis in Axis::ALL {
        let t = tp(&PlantSpec::Thesis(axis), axis, th);
        let axes = RegionAxes::thesis_figure(axis);
        for (name, g) in [("coarse", &coarse), ("fine", &fine)] {
            let m = region_map(&t, g, &axes).unwrap();
            println!(
                "{axis:?} {name}: {} of {} points pass ({:.3}%)",
                m.pass_count,
                axes.len(),
                100.0 * m.pass_count as f64 / axes.len() as f64
            );
        }
    }
}
