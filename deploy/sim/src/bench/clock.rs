//! `flotilla bench clock`: fleet clock error against the truth through emulated links, beside
//! chrony through the same kind of link.
//!
//! Each profile gets fresh namespaces (server, relay, client). The fleet clock client's local
//! clock is skewed by +37 ms and 40 ppm; its truth is the server's monotonic clock, which every
//! namespace shares. Chrony runs as `chronyd -x` (it never sets the clock) in the same server and
//! client namespaces through its own relay with the same profile; its truth is zero offset,
//! since both chronyds read the same kernel clock.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, Stdio};
use std::thread;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use flotilla_clock::testing::{
    is_root, ClockRig, EmulatedHosts, LinkProfile, NetNs, Reading, Relay, CLIENT_FACING_RELAY,
};
use flotilla_clock::LocalClock;

#[derive(clap::Args)]
pub struct Args {
    /// Print one JSON object as the last line.
    #[arg(long)]
    json: bool,
    /// Seconds each profile runs before measuring (both clocks converge meanwhile).
    #[arg(long, default_value_t = 30)]
    settle_s: u64,
    /// Seconds each profile is measured.
    #[arg(long, default_value_t = 30)]
    measure_s: u64,
}

const PROBE_RATE_HZ: f64 = 20.0;
const READ_EVERY: Duration = Duration::from_millis(50);
/// chronyc is a process per reading, so it is asked less often.
const CHRONY_EVERY: usize = 5;
const NTP_RELAY_PORT: u16 = 12300;

struct Figures {
    name: &'static str,
    p50_us: f64,
    p99_us: f64,
    bound_p50_us: f64,
    bound_violations: usize,
    readings: usize,
    chrony: Result<(f64, f64), String>,
}

pub fn run(args: Args, out: &mut dyn Write, err: &mut dyn Write) -> anyhow::Result<ExitCode> {
    if !is_root() {
        bail!("bench clock needs root: it builds network namespaces");
    }
    let chrony_ready = ensure_chrony(err);
    if let Err(reason) = &chrony_ready {
        let _ = writeln!(err, "chrony figures will be null: {reason}");
    }
    let profiles = [
        ("lan", LinkProfile::lan()),
        ("wifi", LinkProfile::wifi()),
        ("asymmetric", LinkProfile::asymmetric()),
    ];
    let mut all = Vec::new();
    for (seed, (name, profile)) in profiles.into_iter().enumerate() {
        let _ = writeln!(
            err,
            "profile {name}: settling {} s, measuring {} s",
            args.settle_s, args.measure_s
        );
        all.push(measure(
            err,
            name,
            profile,
            seed as u64,
            &args,
            chrony_ready.is_ok(),
        )?);
    }
    print_table(out, &all)?;
    if args.json {
        let profiles: Vec<serde_json::Value> = all
            .iter()
            .map(|f| {
                serde_json::json!({
                    "name": f.name,
                    "p50_us": f.p50_us,
                    "p99_us": f.p99_us,
                    "bound_violations": f.bound_violations,
                    "chrony_p50_us": f.chrony.as_ref().ok().map(|c| c.0),
                    "chrony_p99_us": f.chrony.as_ref().ok().map(|c| c.1),
                })
            })
            .collect();
        writeln!(out, "{}", serde_json::json!({ "profiles": profiles }))?;
    }
    Ok(ExitCode::SUCCESS)
}

fn measure(
    err: &mut dyn Write,
    name: &'static str,
    profile: LinkProfile,
    seed: u64,
    args: &Args,
    with_chrony: bool,
) -> anyhow::Result<Figures> {
    let rig = ClockRig::start(
        profile,
        seed,
        PROBE_RATE_HZ,
        LocalClock::synthetic(37_000_000, 40.0),
    )
    .with_context(|| format!("starting the {name} profile"))?;
    let chrony = if with_chrony {
        Chrony::start(rig.hosts(), profile, seed)
    } else {
        Err("chronyd unavailable".into())
    };
    thread::sleep(Duration::from_secs(args.settle_s));
    let mut readings: Vec<Reading> = Vec::new();
    let mut chrony_errors_ns: Vec<f64> = Vec::new();
    let mut chrony_failure = None;
    let end = Instant::now() + Duration::from_secs(args.measure_s);
    let mut tick = 0;
    while Instant::now() < end {
        match rig.read() {
            Ok(reading) => readings.push(reading),
            Err(error) => bail!(
                "profile {name}: fleet clock not synced after {} s: {error}",
                args.settle_s
            ),
        }
        if let (Ok(chrony), 0) = (&chrony, tick % CHRONY_EVERY) {
            match chrony.error_ns() {
                Ok(Some(error)) => chrony_errors_ns.push(error),
                Ok(None) => {}
                Err(error) => chrony_failure = Some(error),
            }
        }
        tick += 1;
        thread::sleep(READ_EVERY);
    }
    let errors: Vec<f64> = readings
        .iter()
        .map(|r| r.error_ns.unsigned_abs() as f64)
        .collect();
    let bounds: Vec<f64> = readings.iter().map(|r| r.bound_ns as f64).collect();
    let chrony_figures = match &chrony {
        Err(reason) => Err(reason.clone()),
        Ok(_) if chrony_errors_ns.is_empty() => {
            Err(chrony_failure.unwrap_or_else(|| "chrony never synchronised".into()))
        }
        Ok(_) => {
            let absolute: Vec<f64> = chrony_errors_ns.iter().map(|e| e.abs()).collect();
            Ok((
                percentile(&absolute, 0.5) / 1e3,
                percentile(&absolute, 0.99) / 1e3,
            ))
        }
    };
    drop(chrony);
    let link = rig.relay().stats();
    let (client, _) = rig.stop();
    let _ = writeln!(err, "profile {name}: link {link:?}");
    if let Ok(stats) = client {
        let _ = writeln!(err, "profile {name}: client {stats:?}");
    }
    Ok(Figures {
        name,
        p50_us: percentile(&errors, 0.5) / 1e3,
        p99_us: percentile(&errors, 0.99) / 1e3,
        bound_p50_us: percentile(&bounds, 0.5) / 1e3,
        bound_violations: readings.iter().filter(|r| !r.inside_bound()).count(),
        readings: readings.len(),
        chrony: chrony_figures,
    })
}

fn percentile(values: &[f64], quantile: f64) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let index = ((sorted.len() as f64 - 1.0) * quantile).round() as usize;
    sorted.get(index).copied().unwrap_or(f64::NAN)
}

fn print_table(out: &mut dyn Write, all: &[Figures]) -> std::io::Result<()> {
    writeln!(
        out,
        "{:<11} {:>9} {:>10} {:>11} {:>10} {:>9} {:>11} {:>11} {:>12}",
        "profile",
        "readings",
        "p50 (µs)",
        "p99 (µs)",
        "bound p50",
        "outside",
        "chrony p50",
        "chrony p99",
        "chrony/ours"
    )?;
    for f in all {
        let (chrony_p50, chrony_p99, ratio) = match &f.chrony {
            Ok((p50, p99)) => (
                format!("{p50:.1}"),
                format!("{p99:.1}"),
                format!("{:.1}x", p99 / f.p99_us),
            ),
            Err(_) => ("null".into(), "null".into(), "-".into()),
        };
        writeln!(
            out,
            "{:<11} {:>9} {:>10.1} {:>11.1} {:>10.0} {:>9} {:>11} {:>11} {:>12}",
            f.name,
            f.readings,
            f.p50_us,
            f.p99_us,
            f.bound_p50_us,
            f.bound_violations,
            chrony_p50,
            chrony_p99,
            ratio
        )?;
    }
    for f in all {
        if let Err(reason) = &f.chrony {
            writeln!(out, "chrony on {}: {reason}", f.name)?;
        }
    }
    Ok(())
}

/// Makes sure `chronyd` and `chronyc` exist, installing Debian's `chrony` when they do not.
fn ensure_chrony(err: &mut dyn Write) -> Result<(), String> {
    if on_path("chronyd") && on_path("chronyc") {
        return Ok(());
    }
    let _ = writeln!(
        err,
        "chronyd is missing: installing the Debian package chrony (apt-get install -y chrony)"
    );
    let install = || {
        Command::new("apt-get")
            .args(["install", "-y", "chrony"])
            .env("DEBIAN_FRONTEND", "noninteractive")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|status| status.success())
    };
    let updated_then_installed = || {
        let _ = Command::new("apt-get")
            .arg("update")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status();
        install()
    };
    if (install() || updated_then_installed()) && on_path("chronyd") {
        Ok(())
    } else {
        Err("apt-get install -y chrony failed".into())
    }
}

fn on_path(program: &str) -> bool {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .chain([PathBuf::from("/usr/sbin")])
        .any(|dir| dir.join(program).is_file())
}

/// A chrony server in the server namespace and a chrony client in the client namespace, talking
/// through their own relay; both processes are killed and their files removed on drop.
struct Chrony<'a> {
    hosts: &'a EmulatedHosts,
    dir: PathBuf,
    daemons: Vec<Child>,
    _relay: Relay,
}

impl<'a> Chrony<'a> {
    fn start(hosts: &'a EmulatedHosts, profile: LinkProfile, seed: u64) -> Result<Self, String> {
        let relay = hosts
            .relay(NTP_RELAY_PORT, 123, profile, seed + 100)
            .map_err(|e| e.to_string())?;
        let dir = std::env::temp_dir().join(format!(
            "flotilla-bench-clock-{}-{seed}",
            std::process::id()
        ));
        let mut chrony = Self {
            hosts,
            dir,
            daemons: Vec::new(),
            _relay: relay,
        };
        chrony.launch(
            &hosts.server,
            "server",
            &[
                "allow".to_string(),
                "local stratum 8".to_string(),
                "port 123".to_string(),
                "cmdport 0".to_string(),
            ],
        )?;
        chrony.launch(&hosts.client, "client", &[
            format!("server {CLIENT_FACING_RELAY} port {NTP_RELAY_PORT} iburst minpoll -4 maxpoll -4"),
            "port 0".to_string(),
            "bindcmdaddress 127.0.0.1".to_string(),
            "cmdport 323".to_string(),
        ])?;
        Ok(chrony)
    }

    fn launch(&mut self, namespace: &NetNs, role: &str, lines: &[String]) -> Result<(), String> {
        let dir = self.dir.join(role);
        fs::create_dir_all(&dir).map_err(|e| format!("creating {}: {e}", dir.display()))?;
        // chronyd refuses a socket directory that others can enter.
        set_private(&dir)?;
        let mut config: Vec<String> = lines.to_vec();
        config.push(format!("pidfile {}", dir.join("chronyd.pid").display()));
        config.push(format!("driftfile {}", dir.join("drift").display()));
        config.push(format!(
            "bindcmdaddress {}",
            dir.join("chronyd.sock").display()
        ));
        let config_path = dir.join("chrony.conf");
        fs::write(&config_path, config.join("\n") + "\n")
            .map_err(|e| format!("writing {}: {e}", config_path.display()))?;
        let log = fs::File::create(dir.join("chronyd.log")).map_err(|e| e.to_string())?;
        let child = namespace
            .command("chronyd")
            .args(["-x", "-d", "-u", "root", "-f"])
            .arg(&config_path)
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .map_err(|e| format!("starting chronyd: {e}"))?;
        self.daemons.push(child);
        Ok(())
    }

    /// Chrony's current error against the truth, once it has synchronised.
    fn error_ns(&self) -> Result<Option<f64>, String> {
        let output = self
            .hosts
            .client
            .command("chronyc")
            .args(["-h", "127.0.0.1", "tracking"])
            .output()
            .map_err(|e| format!("running chronyc: {e}"))?;
        let text = String::from_utf8_lossy(&output.stdout);
        if !output.status.success() {
            return Err(format!(
                "chronyc tracking failed: {}",
                String::from_utf8_lossy(&output.stderr).trim()
            ));
        }
        if text
            .lines()
            .any(|line| line.starts_with("Leap status") && line.contains("Not synchronised"))
        {
            return Ok(None);
        }
        Ok(system_time_error_ns(&text))
    }
}

/// Parses `System time : 0.000002280 seconds fast of NTP time`. The system clock *is* the truth,
/// so chrony's error is the opposite of the offset it believes the clock has.
fn system_time_error_ns(tracking: &str) -> Option<f64> {
    let line = tracking
        .lines()
        .find(|line| line.starts_with("System time"))?;
    let mut words = line.split(':').nth(1)?.split_whitespace();
    let seconds: f64 = words.next()?.parse().ok()?;
    let sign = match words.nth(1)? {
        "fast" => -1.0,
        "slow" => 1.0,
        _ => return None,
    };
    Some(sign * seconds * 1e9)
}

fn set_private(dir: &Path) -> Result<(), String> {
    use std::os::unix::fs::PermissionsExt;
    fs::set_permissions(dir, fs::Permissions::from_mode(0o700))
        .map_err(|e| format!("chmod {}: {e}", dir.display()))
}

impl Drop for Chrony<'_> {
    fn drop(&mut self) {
        for daemon in &mut self.daemons {
            let _ = daemon.kill();
            let _ = daemon.wait();
        }
        let _ = fs::remove_dir_all(&self.dir);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chrony_tracking_offset_is_read_as_the_error_of_its_time() {
        let fast = "Reference ID    : 0A4D0201 (10.77.2.1)\nSystem time     : 0.000002280 seconds fast of NTP time\n";
        assert_eq!(system_time_error_ns(fast).map(f64::round), Some(-2280.0));
        let slow = "System time     : 0.001000000 seconds slow of NTP time\n";
        assert_eq!(
            system_time_error_ns(slow).map(f64::round),
            Some(1_000_000.0)
        );
        assert_eq!(system_time_error_ns("Stratum : 3\n"), None);
    }
}
