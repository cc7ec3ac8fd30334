//! Prints every number quoted in `docs/model-ch2.md`:
//! `cargo test -p sim phantom::report -- --nocapture`.

use super::dynamics::{
    coriolis_matrix, gravity_torque, gravity_torque_jacobian, m11, m22, m22_as_printed, m33,
    mass_matrix, mass_matrix_dot, CoriolisForm,
};
use super::feedback::ClosedLoop;
use super::kinematics::{body_jacobian, hybrid_velocity_map, rotation};
use super::linearize::{linearize_at_rest, thesis_linearization};
use super::nonlinear::PhantomNonlinear;
use super::params::{PhantomParams, EQUILIBRIUM_RAD, G_STANDARD_M_S2};
use super::transfer::{
    compare_tf, derived_joint_angle_tf, derived_velocity_tf, thesis_joint_velocity_tf,
    thesis_velocity_tf,
};
use crate::lti::{zoh_ss, Ss, Tf};
use crate::plant::{Axis, Device};
use nalgebra::{DVector, Vector3};

fn rel(ours: f64, thesis: f64) -> f64 {
    ((ours - thesis) / thesis).abs()
}

fn row(name: &str, thesis: f64, ours: f64) {
    println!(
        "| {name} | {thesis} | {ours:.6} | {:.2e} |",
        rel(ours, thesis)
    );
}

fn poles_desc(t: &Tf) -> String {
    let mut v: Vec<f64> = t.poles().iter().map(|p| -p.re).collect();
    v.sort_by(|a, b| b.partial_cmp(a).unwrap());
    v.iter()
        .map(|p| format!("{p:.4}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn traj_error(axis: Axis, f: f64, ticks: usize) -> f64 {
    let t = 1e-3;
    let ss = Ss::from_tf(&derived_velocity_tf(axis)).unwrap();
    let z = zoh_ss(&ss, t);
    let mut x = DVector::zeros(ss.order());
    let mut dev = PhantomNonlinear::new(t, 4, [true; 3]).unwrap();
    let mut force = [0.0; 3];
    force[axis.index()] = f;
    let (mut num, mut den): (f64, f64) = (0.0, 0.0);
    for _ in 0..ticks {
        let yl = z.c.dot(&x);
        let yn = dev.velocity()[axis.index()];
        num = num.max((yl - yn).abs());
        den = den.max(yl.abs());
        x = &z.phi * &x + &z.gamma * f;
        dev.step(force);
    }
    num / den
}

#[test]
fn print_report() {
    let p = PhantomParams::THESIS;
    let eq = Vector3::from(EQUILIBRIUM_RAD);
    let q = std::f64::consts::FRAC_PI_4;

    println!("\n## Inertias at (0, pi/4, pi/4)\n");
    println!("| quantity | thesis | ours | rel. err |\n|---|---|---|---|");
    row("1/M11 (2-46) vs A(4,4), B(4,1)", 304.05, 1.0 / m11(&p, &eq));
    row("1/M22 (2-47) as printed", 412.13, 1.0 / m22_as_printed(&p));
    row("1/M22 reading", 412.13, 1.0 / m22(&p));
    row("1/M33 (2-50) reading", 1073.1, 1.0 / m33(&p));
    println!("M23(eq) = {:e}", mass_matrix(&p, &eq)[(1, 2)]);

    println!("\n## Gravity\n");
    println!("| quantity | thesis | ours | rel. err |\n|---|---|---|---|");
    let n = gravity_torque(&p, &eq);
    row("N2(pi/4) (2-74), reading with l5", -0.0115, n[1]);
    row("N3(pi/4) (2-75), reading", -0.0521, n[2]);
    for (label, params) in [
        ("g = 9.81", p),
        ("g = 9.80665", p.with_gravity(G_STANDARD_M_S2)),
    ] {
        let sys = ClosedLoop {
            params,
            ..ClosedLoop::THESIS
        };
        let lin = linearize_at_rest(&sys, &eq);
        row(
            &format!("a52 gravity part (2-76), {label}"),
            -4.748,
            lin.a[(4, 1)] + lin.b[(4, 1)],
        );
        row(
            &format!("a63 gravity part (2-76), {label}"),
            55.945,
            lin.a[(5, 2)] + lin.b[(5, 2)],
        );
        let ng = gravity_torque(&params, &eq);
        row(&format!("N2(pi/4), {label}"), -0.0115, ng[1]);
        row(&format!("N3(pi/4), {label}"), -0.0521, ng[2]);
    }

    println!("\n## Alternatives for N2 (2-58) and N3 (2-59), g = 9.81\n");
    let g = p.g_m_s2;
    let (l1, l2, l3, l5, l6) = (p.l1_m, p.l2_m, p.l3_m, p.l5_m, p.l6_m);
    let (ma, mc, mbe, mdf) = (p.m_a_kg, p.m_c_kg, p.m_be_kg, p.m_df_kg);
    let inv_m22 = 1.0 / m22(&p);
    let inv_m33 = 1.0 / m33(&p);
    println!("| reading | N(pi/4) | a52 or a63 gravity part |\n|---|---|---|");
    for (name, c) in [
        (
            "N2 printed: 2 l1 ma + 2 l3 mbe + l1 mc",
            0.5 * g * (2.0 * l1 * ma + 2.0 * l3 * mbe + l1 * mc),
        ),
        (
            "N2 reading: 2 l1 ma + 2 l5 mbe + l1 mc",
            0.5 * g * (2.0 * l1 * ma + 2.0 * l5 * mbe + l1 * mc),
        ),
    ] {
        println!(
            "| {name} | {:.6} | {:.4} |",
            c * q.cos(),
            c * q.sin() * inv_m22
        );
    }
    for (name, c) in [
        (
            "N3 printed, l6 = -0.0527: 2 l2 ma + 2 l3 mc - 2 l6 mdf",
            2.0 * l2 * ma + 2.0 * l3 * mc - 2.0 * l6 * mdf,
        ),
        (
            "N3 printed, l6 = +0.0527: 2 l2 ma + 2 l3 mc - 2|l6| mdf",
            2.0 * l2 * ma + 2.0 * l3 * mc + 2.0 * l6 * mdf,
        ),
        (
            "N3: l2 ma + 2 l3 mc - 2 l6 mdf (l6 = -0.0527)",
            l2 * ma + 2.0 * l3 * mc - 2.0 * l6 * mdf,
        ),
        (
            "N3 reading: l2 ma + 2 l3 mc + 2 l6 mdf (l6 = -0.0527)",
            l2 * ma + 2.0 * l3 * mc + 2.0 * l6 * mdf,
        ),
        (
            "N3: l2 ma + l3 mc + 2 l6 mdf",
            l2 * ma + l3 * mc + 2.0 * l6 * mdf,
        ),
        (
            "N3: 2 l2 ma + 2 l3 mc + 2 l6 mdf",
            2.0 * l2 * ma + 2.0 * l3 * mc + 2.0 * l6 * mdf,
        ),
    ] {
        let c = 0.5 * g * c;
        println!(
            "| {name} | {:.6} | {:.4} |",
            c * q.sin(),
            -c * q.cos() * inv_m33
        );
    }

    println!("\n## A and B at (0, pi/4, pi/4), k = gamma = 1\n");
    let lin = thesis_linearization();
    println!("A =\n{:.6}", lin.a);
    println!("B =\n{:.6}", lin.b);
    println!("residual f(x_eq) = {:e}", lin.residual);
    println!(
        "max cross-axis coupling = {:e}",
        lin.max_cross_axis_coupling()
    );
    println!("| entry | thesis | ours | rel. err |\n|---|---|---|---|");
    row("A(4,4) = -304.05 k1", -304.05, lin.a[(3, 3)]);
    row("A(5,5) = -412.13 k2", -412.13, lin.a[(4, 4)]);
    row("A(6,6) = -1073.1 k3", -1073.1, lin.a[(5, 5)]);
    row(
        "A(4,1) = -304.05 g1 (printed in row 3)",
        -304.05,
        lin.a[(3, 0)],
    );
    row(
        "A(5,2) = a52 = -4.748 - 412.13 g2",
        -4.748 - 412.13,
        lin.a[(4, 1)],
    );
    row(
        "A(6,3) = a63 = 55.945 - 1073.1 g3",
        55.945 - 1073.1,
        lin.a[(5, 2)],
    );
    row("B(4,1)", 304.05, lin.b[(3, 0)]);
    row("B(5,2)", 412.13, lin.b[(4, 1)]);
    row("B(6,3)", 1073.1, lin.b[(5, 2)]);
    println!("A(3,1) ours = {:e}", lin.a[(2, 0)]);

    println!("\n## Joint TFs (2-91)..(2-96)\n");
    let thesis_poles = [
        (Axis::X, [303.04, 1.0033]),
        (Axis::Y, [411.2, 1.014]),
        (Axis::Z, [1072.0, 0.9488]),
    ];
    println!("| axis | num | den (desc) | poles ours | poles thesis | rel. err fast, slow |\n|---|---|---|---|---|---|");
    for (axis, tp) in thesis_poles {
        let h = derived_joint_angle_tf(axis);
        let mut ps: Vec<f64> = h.poles().iter().map(|p| -p.re).collect();
        ps.sort_by(|a, b| b.partial_cmp(a).unwrap());
        println!(
            "| {axis:?} | {:.4} | {:?} | {} | {:?} | {:.1e}, {:.1e} |",
            h.num.coeffs()[0],
            h.den.descending(),
            poles_desc(&h),
            tp,
            rel(ps[0], tp[0]),
            rel(ps[1], tp[1]),
        );
    }
    for axis in Axis::ALL {
        let j = body_jacobian(&p, &eq)[(axis.index(), axis.index())];
        let scale = if axis == Axis::X { 1.0 } else { j * j };
        let ours = super::transfer::derived_joint_velocity_tf(axis).gain(scale);
        let c = compare_tf(&ours, &thesis_joint_velocity_tf(axis));
        println!("joint velocity {axis:?} (scaled by {scale:.6}) vs printed: {c:?}");
    }

    for gains in [
        super::params::FeedbackGains::THESIS,
        super::params::FeedbackGains {
            k_nms_per_rad: [1.0, 2.0, 0.5],
            gamma_nm_per_rad: [2.0, 1.0, 3.0],
        },
    ] {
        let sys = ClosedLoop {
            gains,
            ..ClosedLoop::THESIS
        };
        let lin = linearize_at_rest(&sys, &eq);
        for axis in Axis::ALL {
            let c = compare_tf(
                &super::transfer::joint_angle_tf(&lin, axis),
                &super::transfer::thesis_joint_angle_tf_symbolic(axis, &gains),
            );
            println!(
                "symbolic (2-81..83) {axis:?} k={:?} g={:?}: max rel freq err {:.2e}",
                gains.k_nms_per_rad, gains.gamma_nm_per_rad, c.max_rel_freq_error
            );
        }
    }

    println!("\n## Cartesian velocity TFs (2-98), (2-100), (2-102)\n");
    for axis in Axis::ALL {
        let d = derived_velocity_tf(axis);
        let t = thesis_velocity_tf(axis);
        let j = body_jacobian(&p, &eq)[(axis.index(), axis.index())];
        println!(
            "{axis:?}: J_ii = {j:.6}, derived num {:?} den {:?}; poles {}",
            d.num.descending(),
            d.den.descending(),
            poles_desc(&d)
        );
        println!("   printed poles {}; zeros {:?}", poles_desc(&t), {
            let mut z: Vec<f64> = t.zeros().iter().map(|p| -p.re).collect();
            z.sort_by(|a, b| b.partial_cmp(a).unwrap());
            z
        });
        println!("   comparison derived vs printed: {:?}", compare_tf(&d, &t));
    }
    let prod = derived_velocity_tf(Axis::Y)
        .den
        .mul(&derived_velocity_tf(Axis::Z).den);
    println!("product of derived y, z dens: {:?}", prod.descending());
    let ny = derived_velocity_tf(Axis::Y)
        .num
        .mul(&derived_velocity_tf(Axis::Z).den);
    let nz = derived_velocity_tf(Axis::Z)
        .num
        .mul(&derived_velocity_tf(Axis::Y).den);
    println!("unreduced derived y num: {:?}", ny.descending());
    println!("unreduced derived z num: {:?}", nz.descending());

    println!("\n## Kinematics at (0, pi/4, pi/4)\n");
    println!("R = {:.6}", rotation(&eq));
    println!("J^b = {:.6}", body_jacobian(&p, &eq));
    println!("diag(R,R) J^b = {:.6}", hybrid_velocity_map(&p, &eq));

    println!("\n## Structure checks\n");
    let mut min_eig = f64::INFINITY;
    let mut worst_skew_printed: f64 = 0.0;
    let mut worst_skew_chr: f64 = 0.0;
    let td = Vector3::new(0.7, -0.4, 1.3);
    for i in 0..9 {
        for j in 0..13 {
            for k in 0..13 {
                let th = Vector3::new(
                    -1.0 + 0.25 * i as f64,
                    -1.5 + 0.25 * j as f64,
                    -1.5 + 0.25 * k as f64,
                );
                let m = mass_matrix(&p, &th);
                min_eig = min_eig.min(m.symmetric_eigenvalues().min());
                let md = mass_matrix_dot(&p, &th, &td);
                let np = md - 2.0 * coriolis_matrix(&p, &th, &td, CoriolisForm::Printed);
                let nc = md - 2.0 * coriolis_matrix(&p, &th, &td, CoriolisForm::Christoffel);
                worst_skew_printed = worst_skew_printed.max((np + np.transpose()).norm());
                worst_skew_chr = worst_skew_chr.max((nc + nc.transpose()).norm());
            }
        }
    }
    println!("min eigenvalue of M over theta1 in [-1,1], theta2, theta3 in [-1.5,1.5]: {min_eig:e} kg m^2");
    println!("max |N + N^T|, N = Mdot - 2C, printed C: {worst_skew_printed:e}; Christoffel C: {worst_skew_chr:e}");
    println!(
        "dN/dtheta at eq: {:?}",
        gravity_torque_jacobian(&p, &eq).diagonal()
    );

    println!("\n## Nonlinear vs ZOH linear (T = 1 ms, 4 RK4 substeps, 3000 ticks)\n");
    println!("| axis | F = 1e-3 N | 0.1 N | 1 N | 8.5 N |\n|---|---|---|---|---|");
    for axis in Axis::ALL {
        println!(
            "| {axis:?} | {:.2e} | {:.2e} | {:.2e} | {:.2e} |",
            traj_error(axis, 1e-3, 3000),
            traj_error(axis, 0.1, 3000),
            traj_error(axis, 1.0, 3000),
            traj_error(axis, 8.5, 3000),
        );
    }
}
