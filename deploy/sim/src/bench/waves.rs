//! `flotilla bench waves [--rows R --cols C --frequencies F --dense-frequencies D] [--json]`: the
//! wave model of a 1,000-module brick raft (20 rows of 50 containers, full scale) solved across
//! 50 frequencies with the band LU, beside nalgebra's dense LU of the same matrix at a few of
//! those frequencies (measured here, and extrapolated to all of them), with the largest
//! difference between the two answers.

use std::io::Write;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{bail, Context};
use flotilla_planning::Blueprint;
use flotilla_waves::{period_of_wavelength, Model, Motions, Scale, StiffnessSetting, Structure};
use serde_json::json;

#[derive(clap::Args)]
pub struct Args {
    /// Rows of the raft (brick pattern, odd rows shifted by half a module).
    #[arg(long, default_value_t = 20)]
    rows: usize,
    /// Modules per row.
    #[arg(long, default_value_t = 50)]
    cols: usize,
    /// Frequencies solved by the band LU.
    #[arg(long, default_value_t = 50)]
    frequencies: usize,
    /// Of those, how many the dense LU solves too (0: no baseline; about a minute each at
    /// 1,000 modules).
    #[arg(long, default_value_t = 1)]
    dense_frequencies: usize,
    /// Print one JSON object as the last line.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args, out: &mut dyn Write) -> anyhow::Result<ExitCode> {
    if args.rows < 2 || args.cols < 1 || args.frequencies < 1 {
        bail!("--rows must be at least 2, --cols and --frequencies at least 1");
    }
    if args.dense_frequencies > args.frequencies {
        bail!("--dense-frequencies must not exceed --frequencies");
    }
    let scale = Scale::Full;
    let text: String = (0..args.rows)
        .map(|row| {
            format!(
                "{}{}\n",
                if row % 2 == 1 { " " } else { "" },
                "[]".repeat(args.cols)
            )
        })
        .collect();
    let blueprint = Blueprint::parse(&text).context("generated raft")?;
    let structure = Structure::from_blueprint(&blueprint, scale.module_size());
    let joints = structure.joints().len();
    let stiffness = scale.joint_stiffness(StiffnessSetting::Tension(1.0))?;
    let started = Instant::now();
    let model = Model::new(structure, scale.module(), stiffness)?;
    let build_ms = started.elapsed().as_secs_f64() * 1e3;
    writeln!(out,
        "raft: {} modules ({} rows x {}), {joints} joints, {} unknowns, band half-width {} (built in {build_ms:.1} ms)",
        model.structure().modules(),
        args.rows,
        args.cols,
        model.unknowns(),
        model.band_half_width()
    )?;
    // Periods from a quarter to four times the 88 m wave's, log-spaced.
    let reference = period_of_wavelength(scale.reference_sea().wavelength_m)?;
    let omegas: Vec<f64> = (0..args.frequencies)
        .map(|i| {
            let t = if args.frequencies > 1 {
                i as f64 / (args.frequencies - 1) as f64
            } else {
                0.5
            };
            2.0 * std::f64::consts::PI / (reference * 0.25 * 16f64.powf(t))
        })
        .collect();
    let headings = [
        0.0,
        std::f64::consts::FRAC_PI_4,
        std::f64::consts::FRAC_PI_2,
    ];
    let mut band = model.band_storage();
    let started = Instant::now();
    let mut band_answers: Vec<Vec<Motions>> = Vec::with_capacity(omegas.len());
    for &omega in &omegas {
        band_answers.push(model.motions_with(&mut band, omega, &headings)?);
    }
    let band_s = started.elapsed().as_secs_f64();
    writeln!(
        out,
        "band LU: {} frequencies x {} headings in {band_s:.3} s ({:.1} ms per frequency)",
        omegas.len(),
        headings.len(),
        band_s * 1e3 / omegas.len() as f64
    )?;
    let mut dense_per_frequency_s = None;
    let mut worst_difference = 0.0f64;
    if let Some(step) = omegas.len().checked_div(args.dense_frequencies) {
        let step = step.max(1);
        let picked: Vec<usize> = (0..omegas.len())
            .step_by(step)
            .take(args.dense_frequencies)
            .collect();
        let started = Instant::now();
        for &index in &picked {
            let dense = model.motions_dense(omegas[index], &headings)?;
            let scale_of = dense
                .iter()
                .flatten()
                .flat_map(|q| q.iter().map(|v| v.norm()))
                .fold(0.0f64, f64::max);
            for (a, b) in band_answers[index]
                .iter()
                .flatten()
                .zip(dense.iter().flatten())
            {
                for d in 0..3 {
                    worst_difference = worst_difference.max((a[d] - b[d]).norm() / scale_of);
                }
            }
        }
        let per = started.elapsed().as_secs_f64() / picked.len() as f64;
        dense_per_frequency_s = Some(per);
        writeln!(out,
            "dense LU (nalgebra, same matrix): {} frequencies in {:.2} s ({per:.2} s per frequency; {:.0} s for all {}): band is {:.0}x faster",
            picked.len(),
            per * picked.len() as f64,
            per * omegas.len() as f64,
            omegas.len(),
            per * omegas.len() as f64 / band_s
        )?;
        writeln!(out, "largest difference between the two answers: {worst_difference:.2e} of the largest motion")?;
    }
    if args.json {
        writeln!(
            out,
            "{}",
            json!({
                "modules": model.structure().modules(),
                "joints": joints,
                "unknowns": model.unknowns(),
                "band_half_width": model.band_half_width(),
                "frequencies": omegas.len(),
                "headings": headings.len(),
                "band_s": band_s,
                "dense_per_frequency_s": dense_per_frequency_s,
                "dense_frequencies": args.dense_frequencies,
                "max_relative_difference": worst_difference,
            })
        )?;
    }
    Ok(ExitCode::SUCCESS)
}
