//! `flotilla waves BLUEPRINT [--stiffness ...] [--period S --height M --heading DEG]
//! [--scale pool|full] [--json] [--svg FILE]`: the assembled structure's linear response to a
//! regular wave (module RAOs, joint loads), and optionally its RAOs against period as an SVG.

use std::fmt::Write as _;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use flotilla_planning::Blueprint;
use flotilla_waves::excitation::{MAX_HEIGHT_M, MAX_PERIOD_S};
use flotilla_waves::{
    period_of_wavelength, End, JointStiffness, Model, Response, Scale, StiffnessSetting, Structure,
    Wave,
};
use serde_json::json;

/// The paper's figures for a flat full-scale deck (VII-B).
const PAPER_MOMENT_NM: f64 = 900e3;
const PAPER_SHEAR_N: f64 = 300e3;
/// Periods drawn in the SVG, as factors of the reference sea's period.
const SWEEP_FROM: f64 = 0.12;
const SWEEP_TO: f64 = 2.5;
const SWEEP_POINTS: usize = 60;

#[derive(Clone, Copy, clap::ValueEnum)]
enum ScaleArg {
    /// The paper's 1:12 boats (0.481 m x 0.173 m) in fresh water.
    Pool,
    /// 20 ft ISO containers in sea water (Froude scaling x12).
    Full,
}

/// `flotilla waves`'s options.
#[derive(clap::Args)]
pub struct Args {
    /// Blueprint file (rows of `[]` modules and `##` fixed pieces; see DESIGN.md); every site
    /// filled, every overlapping long side docked.
    blueprint: PathBuf,
    /// Joint stiffness: `tension:F` (winch pretension, a fraction 0..1 of the maximum, through
    /// the bumper's curve), a number (roll stiffness of a brick joint in N m/rad at the chosen
    /// scale), or `rigid` (a flat deck).
    #[arg(long, default_value = "tension:1", allow_hyphen_values = true, value_parser = parse_stiffness)]
    stiffness: StiffnessSetting,
    /// Wave period in seconds (default: the paper's 88 m wave, Froude-scaled).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_period)]
    period: Option<f64>,
    /// Wave height, crest to trough, in metres (default: the paper's 1.25 m, Froude-scaled).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_height)]
    height: Option<f64>,
    /// Direction the waves travel, degrees counter-clockwise from east (0: along the rows).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true, value_parser = parse_heading)]
    heading: f64,
    /// Joints without the docking geometry (the double cone): vertical slip is held by the
    /// tether alone.
    #[arg(long)]
    no_docking_geometry: bool,
    /// Module scale.
    #[arg(long, value_enum, default_value = "pool")]
    scale: ScaleArg,
    /// Print one JSON object: modules (RAOs), connections (loads), period_s and the settings.
    #[arg(long)]
    json: bool,
    /// Also write an SVG: RAOs against period, and a map of the connection loads.
    #[arg(long)]
    svg: Option<PathBuf>,
}

fn parse_number(
    text: &str,
    what: &str,
    range: &str,
    ok: impl Fn(f64) -> bool,
) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(value) if value.is_finite() && ok(value) => Ok(value),
        _ => Err(format!(
            "{what} must be a finite number in {range}, not {text:?}"
        )),
    }
}

fn parse_period(text: &str) -> Result<f64, String> {
    parse_number(
        text,
        "the period (s)",
        &format!("(0, {MAX_PERIOD_S}]"),
        |v| v > 0.0 && v <= MAX_PERIOD_S,
    )
}

fn parse_height(text: &str) -> Result<f64, String> {
    parse_number(
        text,
        "the height (m)",
        &format!("(0, {MAX_HEIGHT_M}]"),
        |v| v > 0.0 && v <= MAX_HEIGHT_M,
    )
}

fn parse_heading(text: &str) -> Result<f64, String> {
    parse_number(text, "the heading (degrees)", "[-360, 360]", |v| {
        v.abs() <= 360.0
    })
}

fn parse_stiffness(text: &str) -> Result<StiffnessSetting, String> {
    if text == "rigid" {
        return Ok(StiffnessSetting::Rigid);
    }
    if let Some(fraction) = text.strip_prefix("tension:") {
        return parse_number(fraction, "the tension fraction", "[0, 1]", |v| {
            (0.0..=1.0).contains(&v)
        })
        .map(StiffnessSetting::Tension);
    }
    parse_number(text, "the roll stiffness (N m/rad)", "[0, 1e15]", |v| {
        (0.0..=1e15).contains(&v)
    })
    .map(StiffnessSetting::RollPerJoint)
    .map_err(|error| format!("{error} (or `tension:F`, or `rigid`)"))
}

/// Runs `flotilla waves`, its summary (or with `--json` its JSON object) to `out`.
pub fn run(args: Args, out: &mut dyn Write) -> anyhow::Result<ExitCode> {
    let name = args.blueprint.display().to_string();
    let bytes = std::fs::read(&args.blueprint).with_context(|| format!("cannot read {name}"))?;
    let blueprint =
        Blueprint::from_bytes(&bytes).map_err(|error| anyhow::anyhow!("{name}: {error}"))?;
    let scale = match args.scale {
        ScaleArg::Pool => Scale::Pool,
        ScaleArg::Full => Scale::Full,
    };
    let reference = scale.reference_sea();
    let period = match args.period {
        Some(period) => period,
        None => period_of_wavelength(reference.wavelength_m)?,
    };
    let wave = Wave::new(
        period,
        args.height.unwrap_or(reference.height_m),
        args.heading,
    )?;
    let mut bumper = scale.bumper();
    if args.no_docking_geometry {
        bumper.docking_cone_rad = None;
    }
    let stiffness = scale
        .joint_stiffness_with(&bumper, args.stiffness)
        .context("joint stiffness")?;
    let structure = Structure::from_blueprint(&blueprint, scale.module_size());
    let model = Model::new(structure, scale.module(), stiffness).context("wave model")?;
    let response = model.response(&wave).context("solving the wave response")?;
    if let Some(path) = &args.svg {
        let reference_period = period_of_wavelength(reference.wavelength_m)?;
        let periods: Vec<f64> = (0..SWEEP_POINTS)
            .map(|i| {
                let t = i as f64 / (SWEEP_POINTS - 1) as f64;
                reference_period * SWEEP_FROM * (SWEEP_TO / SWEEP_FROM).powf(t)
            })
            .collect();
        let sweep = model
            .sweep(&periods, wave.height_m, wave.heading_deg)
            .context("sweeping periods for the SVG")?;
        let svg = render(&model, &response, &sweep, scale);
        std::fs::write(path, svg).with_context(|| format!("cannot write {}", path.display()))?;
    }
    if args.json {
        writeln!(
            out,
            "{}",
            to_json(
                &name,
                &model,
                &response,
                scale,
                args.stiffness,
                &stiffness,
                !args.no_docking_geometry
            )
        )?;
    } else {
        print_summary(
            out,
            &name,
            &model,
            &response,
            scale,
            args.stiffness,
            &stiffness,
        )?;
    }
    Ok(ExitCode::SUCCESS)
}

fn scale_name(scale: Scale) -> &'static str {
    match scale {
        Scale::Pool => "pool",
        Scale::Full => "full",
    }
}

/// Roll (N m/rad) and shear (N/m) stiffness of a brick joint (half a module of overlap).
fn brick_joint(model: &Model, stiffness: &JointStiffness) -> (f64, f64) {
    let overlap = model.params().length_m / 2.0;
    (
        stiffness.roll_per_m * overlap,
        stiffness.shear_per_m * overlap,
    )
}

fn to_json(
    name: &str,
    model: &Model,
    response: &Response,
    scale: Scale,
    setting: StiffnessSetting,
    stiffness: &JointStiffness,
    docking_geometry: bool,
) -> serde_json::Value {
    let modules: Vec<_> = model
        .structure()
        .centres()
        .iter()
        .zip(&response.modules)
        .enumerate()
        .map(|(id, (&(x, y), rao))| {
            json!({
                "id": id, "x": x, "y": y,
                "heave_rao": rao.heave_rao, "roll_rao": rao.roll_rao, "pitch_rao": rao.pitch_rao,
            })
        })
        .collect();
    let side = |end: End| match end {
        End::Module(id) => (json!(id), serde_json::Value::Null),
        End::Fixed(id) => (serde_json::Value::Null, json!(id)),
    };
    let connections: Vec<_> = model
        .structure()
        .joints()
        .iter()
        .zip(&response.joints)
        .map(|(joint, load)| {
            let (south, south_fixed) = side(joint.south);
            let (north, north_fixed) = side(joint.north);
            json!({
                "south": south, "north": north,
                "south_fixed": south_fixed, "north_fixed": north_fixed,
                "y": joint.y, "x_from": joint.x_from, "x_to": joint.x_to,
                "moment_nm": load.moment_nm, "twist_nm": load.twist_nm,
                "shear_n": load.shear_n, "relative_m": load.relative_m,
                "relative_roll_rad": load.relative_roll_rad,
            })
        })
        .collect();
    let (roll, shear) = brick_joint(model, stiffness);
    let peaks = response.peaks();
    let natural = model.module_matrices().natural_periods_s();
    json!({
        "blueprint": name,
        "scale": scale_name(scale),
        "period_s": response.wave.period_s,
        "height_m": response.wave.height_m,
        "heading_deg": response.wave.heading_deg,
        "wavelength_m": response.wavelength_m,
        "stiffness": {
            "setting": setting,
            "roll_nm_per_rad_brick_joint": roll,
            "shear_n_per_m_brick_joint": shear,
            "loss_factor": stiffness.loss_factor,
            "docking_geometry": docking_geometry,
        },
        "module_natural_periods_s": {"heave": natural[0], "roll": natural[1], "pitch": natural[2]},
        "modules": modules,
        "connections": connections,
        "max_moment_nm": peaks.moment_nm,
        "max_twist_nm": peaks.twist_nm,
        "max_shear_n": peaks.shear_n,
        "max_relative_m": peaks.relative_m,
    })
}

fn print_summary(
    out: &mut dyn Write,
    name: &str,
    model: &Model,
    response: &Response,
    scale: Scale,
    setting: StiffnessSetting,
    stiffness: &JointStiffness,
) -> std::io::Result<()> {
    let params = model.params();
    let structure = model.structure();
    writeln!(
        out,
        "{name}: {} modules, {} joints, {} scale ({} m x {} m, {:.1} kg, draft {:.3} m)",
        structure.modules(),
        structure.joints().len(),
        scale_name(scale),
        params.length_m,
        params.width_m,
        params.mass_kg,
        params.draft_m()
    )?;
    let wave = &response.wave;
    writeln!(
        out,
        "wave: period {:.3} s, height {:.3} m, heading {} deg, wavelength {:.2} m",
        wave.period_s, wave.height_m, wave.heading_deg, response.wavelength_m
    )?;
    let (roll, shear) = brick_joint(model, stiffness);
    let setting = match setting {
        StiffnessSetting::Tension(fraction) => format!("tension {fraction} of the maximum"),
        StiffnessSetting::RollPerJoint(_) => "given roll stiffness".to_string(),
        StiffnessSetting::Rigid => "rigid".to_string(),
    };
    writeln!(
        out,
        "joints ({setting}): roll {roll:.4e} N m/rad, shear {shear:.4e} N/m per brick joint"
    )?;
    let [heave_t, roll_t, pitch_t] = model.module_matrices().natural_periods_s();
    writeln!(out,
        "one module's natural periods: heave {heave_t:.3} s, roll {roll_t:.3} s, pitch {pitch_t:.3} s"
    )?;
    let n = response.modules.len() as f64;
    let mean =
        |f: fn(&flotilla_waves::ModuleRao) -> f64| response.modules.iter().map(f).sum::<f64>() / n;
    let [heave, roll_rao, pitch] = response.peak_raos();
    writeln!(out,
        "RAOs (largest / mean): heave {heave:.3} / {:.3} m/m, roll {roll_rao:.4} / {:.4} rad/m, pitch {pitch:.4} / {:.4} rad/m",
        mean(|m| m.heave_rao),
        mean(|m| m.roll_rao),
        mean(|m| m.pitch_rao)
    )?;
    let peaks = response.peaks();
    writeln!(out,
        "largest joint loads: bending {:.4e} N m, twist {:.4e} N m, shear {:.4e} N, relative motion {:.4e} m",
        peaks.moment_nm, peaks.twist_nm, peaks.shear_n, peaks.relative_m
    )?;
    let to_full = scale.to_full();
    writeln!(out,
        "at full scale (Froude: moments x{:.0}, forces x{:.0}): bending {:.0} kN m, twist {:.0} kN m, shear {:.0} kN; \
         the paper's flat deck in 1.25 m, 88 m waves: {:.0} kN m, up to {:.0} kN",
        to_full.powi(4),
        to_full.powi(3),
        peaks.moment_nm * to_full.powi(4) / 1e3,
        peaks.twist_nm * to_full.powi(4) / 1e3,
        peaks.shear_n * to_full.powi(3) / 1e3,
        PAPER_MOMENT_NM / 1e3,
        PAPER_SHEAR_N / 1e3
    )?;
    Ok(())
}

const PLOT_W: f64 = 520.0;
const PLOT_H: f64 = 300.0;
const MARGIN: f64 = 50.0;
const MAP_W: f64 = 520.0;

/// RAOs (largest over the modules; roll and pitch per unit wave slope) against period on the
/// left, the structure coloured by joint bending moment on the right.
fn render(model: &Model, response: &Response, sweep: &[Response], scale: Scale) -> String {
    let width = 2.0 * MARGIN + PLOT_W + MARGIN + MAP_W + MARGIN;
    let height = 2.0 * MARGIN + PLOT_H;
    let mut svg = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" font-family="sans-serif" font-size="11">"#
    );
    svg.push('\n');
    let _ = writeln!(
        svg,
        r##"<rect width="{width:.0}" height="{height:.0}" fill="#fff"/>"##
    );
    plot_raos(&mut svg, response, sweep, scale);
    plot_map(&mut svg, model, response);
    svg.push_str("</svg>\n");
    svg
}

fn plot_raos(svg: &mut String, response: &Response, sweep: &[Response], scale: Scale) {
    let (x0, y0) = (MARGIN, MARGIN);
    let periods: Vec<f64> = sweep.iter().map(|r| r.wave.period_s).collect();
    let (t_min, t_max) = (
        periods.first().copied().unwrap_or(0.1).ln(),
        periods.last().copied().unwrap_or(1.0).ln(),
    );
    // Roll and pitch per unit slope (RAO / k): 1 for a module following a long wave.
    let series: [(&str, &str, Vec<f64>); 3] = [
        (
            "heave (m/m)",
            "#1f77b4",
            sweep.iter().map(|r| r.peak_raos()[0]).collect(),
        ),
        (
            "roll / k",
            "#d62728",
            sweep
                .iter()
                .map(|r| r.peak_raos()[1] / r.wave.wavenumber())
                .collect(),
        ),
        (
            "pitch / k",
            "#2ca02c",
            sweep
                .iter()
                .map(|r| r.peak_raos()[2] / r.wave.wavenumber())
                .collect(),
        ),
    ];
    let y_max = series
        .iter()
        .flat_map(|(_, _, values)| values.iter().copied())
        .filter(|v| v.is_finite())
        .fold(1.0f64, f64::max)
        .min(10.0)
        * 1.1;
    let px = |t: f64| x0 + (t.ln() - t_min) / (t_max - t_min).max(1e-9) * PLOT_W;
    let py = |v: f64| y0 + PLOT_H - (v.min(y_max) / y_max) * PLOT_H;
    let _ = writeln!(
        svg,
        r##"<rect x="{x0}" y="{y0}" width="{PLOT_W}" height="{PLOT_H}" fill="none" stroke="#333"/>"##
    );
    let _ = writeln!(
        svg,
        r#"<text x="{x0}" y="{:.1}">largest RAO over the modules against wave period (s), {} scale, heading {} deg</text>"#,
        y0 - 8.0,
        scale_name(scale),
        response.wave.heading_deg
    );
    for tick in [0.0, 0.25, 0.5, 0.75, 1.0] {
        let v = tick * y_max;
        let _ = writeln!(
            svg,
            r##"<text x="{:.1}" y="{:.1}" text-anchor="end" fill="#555">{v:.2}</text>"##,
            x0 - 4.0,
            py(v) + 4.0
        );
    }
    for &t in periods.iter().step_by(SWEEP_POINTS / 6) {
        let _ = writeln!(
            svg,
            r##"<text x="{:.1}" y="{:.1}" text-anchor="middle" fill="#555">{t:.2}</text>"##,
            px(t),
            y0 + PLOT_H + 14.0
        );
    }
    for (index, (label, colour, values)) in series.iter().enumerate() {
        let points: Vec<String> = periods
            .iter()
            .zip(values)
            .filter(|(_, v)| v.is_finite())
            .map(|(&t, &v)| format!("{:.1},{:.1}", px(t), py(v)))
            .collect();
        let _ = writeln!(
            svg,
            r#"<polyline fill="none" stroke="{colour}" stroke-width="1.5" points="{}"/>"#,
            points.join(" ")
        );
        let _ = writeln!(
            svg,
            r#"<text x="{:.1}" y="{:.1}" fill="{colour}">{label}</text>"#,
            x0 + PLOT_W - 90.0,
            y0 + 16.0 + 14.0 * index as f64
        );
    }
    let chosen = response.wave.period_s;
    if chosen.ln() >= t_min && chosen.ln() <= t_max {
        let _ = writeln!(
            svg,
            r##"<line x1="{x:.1}" y1="{y0}" x2="{x:.1}" y2="{:.1}" stroke="#999" stroke-dasharray="4 3"/>"##,
            y0 + PLOT_H,
            x = px(chosen)
        );
    }
}

fn plot_map(svg: &mut String, model: &Model, response: &Response) {
    let structure = model.structure();
    let params = model.params();
    let (l, b) = (params.length_m, params.width_m);
    let points = structure
        .centres()
        .iter()
        .chain(structure.fixed_centres())
        .copied();
    let (mut min_x, mut max_x, mut min_y, mut max_y) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in points {
        min_x = min_x.min(x - l / 2.0);
        max_x = max_x.max(x + l / 2.0);
        min_y = min_y.min(y - b / 2.0);
        max_y = max_y.max(y + b / 2.0);
    }
    let ppm = (MAP_W / (max_x - min_x)).min(PLOT_H / (max_y - min_y));
    let x0 = 2.0 * MARGIN + PLOT_W + MARGIN;
    let px = |x: f64| x0 + (x - min_x) * ppm;
    let py = |y: f64| MARGIN + (max_y - y) * ppm;
    let peak = response.peaks().moment_nm;
    let _ = writeln!(
        svg,
        r#"<text x="{x0}" y="{:.1}">joint bending moment (largest {peak:.3e} N m), width: shear</text>"#,
        MARGIN - 8.0
    );
    let footprint = |svg: &mut String, (x, y): (f64, f64), style: &str| {
        let _ = writeln!(
            svg,
            r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" {style}/>"#,
            px(x - l / 2.0),
            py(y + b / 2.0),
            l * ppm,
            b * ppm
        );
    };
    for &centre in structure.fixed_centres() {
        footprint(svg, centre, r##"fill="#8a7f70" stroke="#333""##);
    }
    for &centre in structure.centres() {
        footprint(svg, centre, r##"fill="#eee6d2" stroke="#6b5a36""##);
    }
    let peak_shear = response.peaks().shear_n;
    for (joint, load) in structure.joints().iter().zip(&response.joints) {
        let level = if peak > 0.0 {
            load.moment_nm / peak
        } else {
            0.0
        };
        // Grey (no load) to red (the largest).
        let red = (200.0 + 55.0 * level).round() as u8;
        let fade = (200.0 * (1.0 - level)).round() as u8;
        let stroke = if peak_shear > 0.0 {
            1.0 + 5.0 * load.shear_n / peak_shear
        } else {
            1.0
        };
        let _ = writeln!(
            svg,
            r#"<line x1="{:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="rgb({red},{fade},{fade})" stroke-width="{stroke:.1}"><title>{:.3e} N m, {:.3e} N</title></line>"#,
            px(joint.x_from),
            px(joint.x_to),
            load.moment_nm,
            load.shear_n,
            y = py(joint.y)
        );
    }
}
