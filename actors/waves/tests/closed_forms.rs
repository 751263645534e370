//! The wave model against closed forms and limits: natural periods of one module, a raft
//! following long waves, symmetry, the rigid and the hinge-free limits, and the full-scale loads
//! beside the paper's figures.

use std::f64::consts::PI;

use flotilla_planning::Blueprint;
use flotilla_waves::excitation::froude_krylov;
use flotilla_waves::module::GRAVITY;
use flotilla_waves::{
    period_of_wavelength, End, Model, Motions, Scale, StiffnessSetting, Structure, Wave,
};
use nalgebra::{Complex, Matrix3, Vector3};

type C = Complex<f64>;

fn model(text: &str, scale: Scale, setting: StiffnessSetting) -> Model {
    let blueprint = Blueprint::parse(text).unwrap();
    let structure = Structure::from_blueprint(&blueprint, scale.module_size());
    Model::new(
        structure,
        scale.module(),
        scale.joint_stiffness(setting).unwrap(),
    )
    .unwrap()
}

fn lone_module(x: f64, y: f64, scale: Scale) -> Model {
    let structure = Structure::new(vec![(x, y)], vec![], vec![]).unwrap();
    Model::new(
        structure,
        scale.module(),
        scale
            .joint_stiffness(StiffnessSetting::Tension(1.0))
            .unwrap(),
    )
    .unwrap()
}

/// A brick rectangle of `rows` rows of `cols` modules, odd rows shifted by half a module.
fn rectangle(rows: usize, cols: usize) -> String {
    (0..rows)
        .map(|row| {
            format!(
                "{}{}\n",
                if row % 2 == 1 { " " } else { "" },
                "[]".repeat(cols)
            )
        })
        .collect()
}

#[test]
fn one_module_heaves_in_quadrature_with_its_force_at_the_closed_form_natural_period() {
    let params = Scale::Pool.module();
    let (l, b, m, rho) = (
        params.length_m,
        params.width_m,
        params.mass_kg,
        params.water_density,
    );
    let added = rho * PI * b * b * l / 8.0;
    let period = 2.0 * PI * ((m + added) / (rho * GRAVITY * l * b)).sqrt();
    let model = lone_module(0.0, 0.0, Scale::Pool);
    let from_model = model.module_matrices().natural_periods_s()[0];
    assert!(
        (from_model - period).abs() < 1e-12,
        "{from_model} vs {period}"
    );
    let omega = 2.0 * PI / period;
    let z = model.motions(omega, &[0.0]).unwrap()[0][0][0];
    let force = froude_krylov(&params, omega * omega / GRAVITY, 0.0, 0.0, 0.0)[0];
    let ratio = z / force;
    // At resonance Z = i omega B: the response lags the force by 90 degrees.
    assert!(ratio.re.abs() < 1e-9 * ratio.norm(), "{ratio}");
    let damping = model.module_matrices().damping[0];
    assert!((ratio.norm() * omega * damping - 1.0).abs() < 1e-9);
    // Pool module: about 0.79 s, close to the paper's 1 m pool waves (0.8 s).
    assert!((0.7..0.9).contains(&period), "{period}");
}

#[test]
fn one_module_rolls_in_quadrature_with_its_moment_at_the_closed_form_roll_period() {
    let params = Scale::Pool.module();
    let (l, b, h, m, rho) = (
        params.length_m,
        params.width_m,
        params.height_m,
        params.mass_kg,
        params.water_density,
    );
    let draft = m / (rho * l * b);
    let gm = draft / 2.0 + b * b / (12.0 * draft) - draft / 2.0;
    let inertia = m * (b * b + h * h) / 12.0 + rho * PI * b.powi(4) * l / 128.0;
    let period = 2.0 * PI * (inertia / (rho * GRAVITY * (m / rho) * gm)).sqrt();
    let model = lone_module(0.0, 0.0, Scale::Pool);
    let omega = 2.0 * PI / period;
    let beam = PI / 2.0;
    let roll = model.motions(omega, &[beam]).unwrap()[0][0][1];
    let moment = froude_krylov(&params, omega * omega / GRAVITY, beam, 0.0, 0.0)[1];
    let ratio = roll / moment;
    assert!(ratio.re.abs() < 1e-9 * ratio.norm(), "{ratio}");
    assert!(
        (model.module_matrices().natural_periods_s()[1] - period).abs() < 1e-12,
        "roll period {period}"
    );
}

#[test]
fn a_rigid_raft_follows_waves_much_longer_than_itself() {
    let model = model(&rectangle(6, 4), Scale::Pool, StiffnessSetting::Rigid);
    // The raft is about 2 m by 1 m; the wave is 200 m long.
    let period = period_of_wavelength(200.0).unwrap();
    let k = 2.0 * PI / 200.0;
    for (heading, pitch_slope, roll_slope) in [(0.0, k, 0.0), (90.0, 0.0, k)] {
        let response = model
            .response(&Wave::new(period, 0.1, heading).unwrap())
            .unwrap();
        for module in &response.modules {
            assert!((module.heave_rao - 1.0).abs() < 0.01, "{module:?}");
            assert!(
                (module.pitch_rao - pitch_slope).abs() < 0.01 * k,
                "{module:?}"
            );
            assert!(
                (module.roll_rao - roll_slope).abs() < 0.01 * k,
                "{module:?}"
            );
        }
    }
}

#[test]
fn a_structure_symmetric_about_the_wave_direction_carries_mirrored_loads() {
    // Rows 0 and 2 mirror each other about row 1; waves travel east, along the mirror line.
    let model = model(
        "[][][]\n [][][]\n[][][]\n",
        Scale::Pool,
        StiffnessSetting::Tension(0.3),
    );
    let response = model.response(&Wave::new(0.9, 0.05, 0.0).unwrap()).unwrap();
    let structure = model.structure();
    let centres = structure.centres();
    let mirror_y = centres[3].1;
    let mut pairs = 0;
    for (a, joint) in structure.joints().iter().enumerate() {
        let mirrored = structure.joints().iter().position(|other| {
            (other.y - (2.0 * mirror_y - joint.y)).abs() < 1e-9
                && (other.x_from - joint.x_from).abs() < 1e-9
                && (other.x_to - joint.x_to).abs() < 1e-9
        });
        let b = mirrored.expect("every joint has a mirror image");
        let (la, lb) = (response.joints[a], response.joints[b]);
        let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * (1.0 + x.abs().max(y.abs()));
        assert!(close(la.moment_nm, lb.moment_nm), "{la:?} {lb:?}");
        assert!(close(la.shear_n, lb.shear_n), "{la:?} {lb:?}");
        assert!(close(la.relative_m, lb.relative_m), "{la:?} {lb:?}");
        pairs += 1;
    }
    assert_eq!(pairs, structure.joints().len());
    assert!(response.peaks().moment_nm > 0.0);
    // Module i of row 0 mirrors module i of row 2.
    for i in 0..3 {
        let (top, bottom) = (response.modules[i], response.modules[6 + i]);
        assert!((top.heave_rao - bottom.heave_rao).abs() < 1e-9);
        assert!((top.roll_rao - bottom.roll_rao).abs() < 1e-9);
    }
}

/// The raft as one rigid body: motions about the origin mapped to each module.
fn rigid_body_motions(model: &Model, omega: f64, heading: f64) -> Motions {
    let m = model.module_matrices();
    let k = omega * omega / GRAVITY;
    let mut z = Matrix3::<C>::zeros();
    let mut f = Vector3::<C>::zeros();
    let map = |(x, y): (f64, f64)| {
        Matrix3::new(1.0, y, -x, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0).map(|v| C::new(v, 0.0))
    };
    let diagonal = Matrix3::from_diagonal(&Vector3::from_fn(|d, _| {
        C::new(
            m.hydrostatic[d] - omega * omega * (m.mass[d] + m.added_mass[d]),
            omega * m.damping[d],
        )
    }));
    for &(x, y) in model.structure().centres() {
        let t = map((x, y));
        z += t.transpose() * diagonal * t;
        let forces = froude_krylov(model.params(), k, heading, x, y);
        f += t.transpose() * Vector3::from_column_slice(&forces);
    }
    let q = z.lu().solve(&f).unwrap();
    model
        .structure()
        .centres()
        .iter()
        .map(|&centre| {
            let qi = map(centre) * q;
            [qi[0], qi[1], qi[2]]
        })
        .collect()
}

#[test]
fn very_stiff_joints_move_the_raft_as_one_rigid_body() {
    let model = model(&rectangle(5, 4), Scale::Pool, StiffnessSetting::Rigid);
    for (period, heading) in [(0.6, 0.0), (1.1, 30f64.to_radians()), (2.0, PI / 2.0)] {
        let omega = 2.0 * PI / period;
        let flexible = &model.motions(omega, &[heading]).unwrap()[0];
        let rigid = rigid_body_motions(&model, omega, heading);
        let scale = rigid.iter().map(|q| q[0].norm()).fold(0.0, f64::max);
        for (a, b) in flexible.iter().zip(&rigid) {
            assert!((a[0] - b[0]).norm() < 0.01 * scale, "heave {a:?} {b:?}");
        }
    }
    // Compliant joints at the same period do not: the raft bends.
    let soft = model_with(&rectangle(5, 4), StiffnessSetting::Tension(0.0));
    let omega = 2.0 * PI / 0.6;
    let flexible = &soft.motions(omega, &[0.0]).unwrap()[0];
    let rigid = rigid_body_motions(&soft, omega, 0.0);
    let worst = flexible
        .iter()
        .zip(&rigid)
        .map(|(a, b)| (a[0] - b[0]).norm())
        .fold(0.0, f64::max);
    assert!(worst > 0.05, "{worst}");
}

fn model_with(text: &str, setting: StiffnessSetting) -> Model {
    model(text, Scale::Pool, setting)
}

#[test]
fn joints_without_stiffness_leave_every_module_to_float_on_its_own() {
    let model = model_with(&rectangle(3, 3), StiffnessSetting::RollPerJoint(0.0));
    let omega = 2.0 * PI / 0.7;
    let heading = 0.4;
    let together = &model.motions(omega, &[heading]).unwrap()[0];
    for (index, &(x, y)) in model.structure().centres().iter().enumerate() {
        let alone = lone_module(x, y, Scale::Pool)
            .motions(omega, &[heading])
            .unwrap()[0][0];
        for d in 0..3 {
            assert!(
                (together[index][d] - alone[d]).norm() < 1e-9 * (1.0 + alone[d].norm()),
                "module {index} dof {d}"
            );
        }
    }
    let response = model.response(&Wave::new(0.7, 0.05, 0.0).unwrap()).unwrap();
    assert!(response.peaks().moment_nm == 0.0 && response.peaks().shear_n == 0.0);
    assert!(response.peaks().relative_m > 0.0);
}

#[test]
fn the_band_solver_agrees_with_a_dense_lu() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../deploy/blueprints/harbour.txt"
    ))
    .unwrap();
    let model = model_with(&text, StiffnessSetting::Tension(0.5));
    for period in [0.5, 1.0, 3.0] {
        let omega = 2.0 * PI / period;
        let headings = [0.0, 1.0];
        let band = model.motions(omega, &headings).unwrap();
        let dense = model.motions_dense(omega, &headings).unwrap();
        for (a, b) in band.iter().flatten().zip(dense.iter().flatten()) {
            for d in 0..3 {
                assert!((a[d] - b[d]).norm() < 1e-8 * (1.0 + b[d].norm()));
            }
        }
    }
    assert!(model.band_half_width() < model.unknowns() / 2);
}

#[test]
fn joints_to_a_fixed_ramp_hold_the_modules_next_to_it() {
    let model = model_with("##\n []\n[]\n", StiffnessSetting::Rigid);
    let response = model
        .response(&Wave::new(1.0, 0.05, 90.0).unwrap())
        .unwrap();
    assert!(matches!(model.structure().joints()[0].north, End::Fixed(0)));
    // The module docked to the ramp barely heaves; the loads are carried by the ramp's joint.
    assert!(
        response.modules[0].heave_rao < 0.1,
        "{:?}",
        response.modules
    );
    assert!(response.joints[0].shear_n > response.joints[1].shear_n);
}

/// The paper's case at full scale: a square raft about one wavelength across (15 containers by
/// 36 rows, 91.5 m x 87.8 m) in a regular wave of 1.25 m height and 88 m length, `heading_deg`;
/// the largest joint (bending or twist) moment, shear and relative motion.
fn full_scale_peaks(setting: StiffnessSetting, heading_deg: f64) -> (f64, f64, f64) {
    let model = model(&rectangle(36, 15), Scale::Full, setting);
    let period = period_of_wavelength(88.0).unwrap();
    let response = model
        .response(&Wave::new(period, 1.25, heading_deg).unwrap())
        .unwrap();
    let p = response.peaks();
    eprintln!(
        "{setting:?} heading {heading_deg}: bending {:.0} kN m, twist {:.0} kN m, shear {:.0} kN, relative {:.4} m",
        p.moment_nm / 1e3,
        p.twist_nm / 1e3,
        p.shear_n / 1e3,
        p.relative_m
    );
    (p.moment_nm.max(p.twist_nm), p.shear_n, p.relative_m)
}

#[test]
fn a_flat_full_scale_deck_needs_loads_of_the_papers_order_and_compliance_relaxes_them() {
    const PAPER_MOMENT_NM: f64 = 900e3;
    const PAPER_SHEAR_N: f64 = 300e3;
    for heading in [0.0, 90.0] {
        let (moment, shear, relative) = full_scale_peaks(StiffnessSetting::Rigid, heading);
        // Same order of magnitude as the paper's figures in head and beam seas.
        assert!(
            (0.1..10.0).contains(&(moment / PAPER_MOMENT_NM)),
            "heading {heading}: {moment}"
        );
        assert!(
            (1.0 / 3.0..3.0).contains(&(shear / PAPER_SHEAR_N)),
            "heading {heading}: {shear}"
        );
        assert!(relative < 1e-3, "a flat deck: {relative} m");
        let (max_moment, _, max_relative) =
            full_scale_peaks(StiffnessSetting::Tension(1.0), heading);
        let (slack_moment, _, slack_relative) =
            full_scale_peaks(StiffnessSetting::Tension(0.0), heading);
        assert!(max_moment <= moment * 1.001, "{max_moment} vs {moment}");
        assert!(slack_moment < 0.5 * moment, "{slack_moment} vs {moment}");
        // The slack raft bends with the wave; the stiffer, the flatter.
        assert!(slack_relative > max_relative && max_relative > 10.0 * relative);
    }
}

#[test]
fn a_rigid_rafts_bending_moment_in_beam_seas_matches_the_distributed_load_closed_form() {
    // Per metre along the rows, a raft of width W = 2c in waves travelling across it carries the
    // pressure rho g a s exp(-i k y) against its own restoring, inertia and damping per area,
    // zeta = rho g - omega^2 mu + i omega beta, moving rigidly (w = Z + R y). The moment about
    // the middle line is that of the load on the northern half.
    let (rows, cols) = (36, 15);
    let model = model(&rectangle(rows, cols), Scale::Full, StiffnessSetting::Rigid);
    let params = *model.params();
    let m = model.module_matrices();
    let area = params.length_m * params.width_m;
    let wave = Wave::new(period_of_wavelength(88.0).unwrap(), 1.25, 90.0).unwrap();
    let (omega, k, a) = (wave.omega(), wave.wavenumber(), wave.amplitude_m());
    let rho_g = params.water_density * GRAVITY;
    let zeta = C::new(
        rho_g - omega * omega * (m.mass[0] + m.added_mass[0]) / area,
        omega * m.damping[0] / area,
    );
    let p = rho_g * a * (-k * params.draft_m()).exp();
    let c = rows as f64 * params.width_m / 2.0;
    let i = C::new(0.0, 1.0);
    let p0 = 2.0 * (k * c).sin() / k;
    let p1 = -2.0 * i * ((k * c).sin() / (k * k) - c * (k * c).cos() / k);
    let heave = p * p0 / (zeta * 2.0 * c);
    let roll = p * p1 / (zeta * (2.0 * c).powi(3) / 12.0);
    let half_moment = ((-i * k * c).exp() * (1.0 + i * k * c) - 1.0) / (k * k);
    let per_metre = p * half_moment - zeta * (heave * c * c / 2.0 + roll * c.powi(3) / 3.0);
    let expected = per_metre.norm() * cols as f64 * params.length_m;
    let response = model.response(&wave).unwrap();
    let centres = model.structure().centres();
    let middle = centres.iter().map(|c| c.1).sum::<f64>() / centres.len() as f64;
    let on_middle: f64 = model
        .structure()
        .joints()
        .iter()
        .zip(&response.joints)
        .filter(|(joint, _)| (joint.y - middle).abs() < 1e-6)
        .map(|(_, load)| load.moment_nm)
        .sum();
    assert!(on_middle > 0.0, "joints on the middle line");
    assert!(
        (on_middle / expected - 1.0).abs() < 0.05,
        "model {on_middle:.0} N m, closed form {expected:.0} N m"
    );
    eprintln!("middle line: model {on_middle:.0} N m, closed form {expected:.0} N m");
}

#[test]
fn a_long_compliant_chain_bends_like_a_beam_on_an_elastic_foundation() {
    // A column of 200 pool modules docked along their whole length, waves travelling along it:
    // far from its ends it is a beam of EI = k_r B on the water's foundation rho g L, and
    // w = rho g L a s / (rho g L - omega^2 mu + i omega beta + EI (1 + i eta) k^4),
    // M = EI (1 + i eta) k^2 w.
    let scale = Scale::Pool;
    let params = scale.module();
    let (l, b) = (params.length_m, params.width_m);
    let wavelength = 20.0 * b;
    let k = 2.0 * PI / wavelength;
    let rho_g_l = params.water_density * GRAVITY * l;
    // The joint stiffness that makes bending carry as much as the foundation.
    let roll_per_joint = rho_g_l / (b * k.powi(4));
    let model = model(
        &"[]\n".repeat(200),
        scale,
        // A full-length overlap is twice a brick joint.
        StiffnessSetting::RollPerJoint(roll_per_joint / 2.0),
    );
    let (total_shear, roll) = model.springs()[0].totals();
    assert!((roll - roll_per_joint).abs() < 1e-6 * roll_per_joint);
    assert!(total_shear > 1e3 * rho_g_l * b, "nearly shear-rigid joints");
    let wave = Wave::new(period_of_wavelength(wavelength).unwrap(), 0.01, 90.0).unwrap();
    let response = model.response(&wave).unwrap();
    let m = model.module_matrices();
    let omega = wave.omega();
    let eta = model.springs()[0].loss_factor;
    let ei = C::new(roll_per_joint * b, roll_per_joint * b * eta);
    let s = (-k * params.draft_m()).exp();
    let foundation = C::new(
        rho_g_l - omega * omega * (m.mass[0] + m.added_mass[0]) / b,
        omega * m.damping[0] / b,
    );
    let w = rho_g_l * s / (foundation + ei * k.powi(4));
    let moment = (ei * k * k * w).norm() * wave.amplitude_m();
    let middle = 100;
    let heave = response.modules[middle].heave_rao;
    assert!(
        (heave / w.norm() - 1.0).abs() < 0.05,
        "heave {heave} vs {}",
        w.norm()
    );
    let joint_moment = response.joints[middle].moment_nm;
    assert!(
        (joint_moment / moment - 1.0).abs() < 0.05,
        "moment {joint_moment} vs {moment}"
    );
    // Bending halves the heave of a free module here: the joints matter.
    assert!(heave < 0.7 * (rho_g_l * s / foundation).norm());
}
