//! Fleet clock accuracy over real UDP between network namespaces, through the link emulator, with
//! the client's local clock skewed by +37 ms and 40 ppm so that the truth is known. The tests that
//! need namespaces fail, saying they need root, when not run as root (CI runs as root).

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};

use flotilla_clock::testing::{is_root, ClockRig, LinkProfile, Reading};
use flotilla_clock::{ClockModel, ClockPublisher, FleetClock, LocalClock, NotSynced};

const RATE_HZ: f64 = 20.0;

fn skewed_clock() -> LocalClock {
    LocalClock::synthetic(37_000_000, 40.0)
}

/// A model file removed when the test ends, pass or fail.
struct Prefix(String);

impl Prefix {
    fn new(name: &str) -> Self {
        Self(format!("test{}_{name}", std::process::id()))
    }
}

impl Drop for Prefix {
    fn drop(&mut self) {
        let _ = ClockPublisher::remove(&self.0);
    }
}

/// The emulated hosts for `test`; fails the test when not run as root, never skips it.
fn rig(test: &str, profile: LinkProfile) -> ClockRig {
    assert!(
        is_root(),
        "{test} needs root: network namespaces (run the tests as root, as CI does)"
    );
    ClockRig::start(profile, 6, RATE_HZ, skewed_clock()).expect("emulated hosts start")
}

fn wait_for_sync(rig: &ClockRig) {
    let deadline = Instant::now() + Duration::from_secs(10);
    while rig.read().is_err() {
        assert!(
            Instant::now() < deadline,
            "no sync within 10 s: {:?}",
            rig.read()
        );
        thread::sleep(Duration::from_millis(20));
    }
}

/// Reads every `every` for `duration`, checking each reading against its bound and the last one.
fn watch(
    rig: &ClockRig,
    duration: Duration,
    every: Duration,
    last_fleet: &mut i64,
) -> Vec<Reading> {
    let end = Instant::now() + duration;
    let mut readings = Vec::new();
    while Instant::now() < end {
        let reading = rig.read().expect("stays synced");
        assert!(
            reading.inside_bound(),
            "truth outside the bound: {reading:?}"
        );
        assert!(
            reading.fleet_ns >= *last_fleet,
            "fleet time went backwards: {reading:?} after {last_fleet}"
        );
        *last_fleet = reading.fleet_ns;
        readings.push(reading);
        thread::sleep(every);
    }
    readings
}

fn p99_error_us(readings: &[Reading]) -> f64 {
    let mut errors: Vec<u64> = readings.iter().map(|r| r.error_ns.unsigned_abs()).collect();
    errors.sort_unstable();
    errors[(errors.len() * 99 / 100).min(errors.len() - 1)] as f64 / 1e3
}

#[test]
fn fleet_clock_says_not_synced_before_the_first_sync() {
    let prefix = Prefix::new("unsynced");
    let clock = FleetClock::open(&prefix.0).expect("valid prefix");
    assert!(matches!(clock.now(), Err(NotSynced::NoModel(_))));
    let publisher = ClockPublisher::create(&prefix.0, skewed_clock()).expect("publisher");
    assert_eq!(clock.now(), Err(NotSynced::AwaitingFirstSync));
    let status = clock.status().expect("status");
    assert!(!status.synced && status.publisher_running);
    drop(publisher);
    assert!(!clock.status().expect("status").publisher_running);
}

#[test]
fn a_second_publisher_for_the_same_prefix_is_refused() {
    let prefix = Prefix::new("twice");
    let _first = ClockPublisher::create(&prefix.0, skewed_clock()).expect("first publisher");
    assert!(ClockPublisher::create(&prefix.0, skewed_clock()).is_err());
}

#[test]
fn a_restarted_publisher_keeps_the_synced_model_unless_its_local_clock_changed() {
    let prefix = Prefix::new("restart");
    let clock = FleetClock::open(&prefix.0).expect("valid prefix");
    let first = ClockPublisher::create(&prefix.0, skewed_clock()).expect("publisher");
    first.publish(&numbered_model(5));
    drop(first);
    // Readers keep reading while no client runs.
    assert!(clock.now().is_ok());
    let again = ClockPublisher::create(&prefix.0, skewed_clock()).expect("publisher");
    assert!(again.inherited());
    assert_eq!(clock.model().expect("model"), numbered_model(5));
    drop(again);
    let other_clock =
        ClockPublisher::create(&prefix.0, LocalClock::monotonic()).expect("publisher");
    assert!(!other_clock.inherited());
    assert_eq!(clock.now(), Err(NotSynced::AwaitingFirstSync));
}

/// A model whose every field is derived from `i`, so a torn read shows as a mismatch.
fn numbered_model(i: i64) -> ClockModel {
    ClockModel {
        local_ref_ns: i,
        fleet_ref_ns: 3 * i,
        rate: 1.0 + i as f64 * 1e-12,
        slew_rate: 0.0,
        slew_until_ns: i,
        bound_ns: i as f64,
        bound_growth_ns_per_s: 2.0 * i as f64,
        bound_wander_ns_per_s2: 0.0,
        samples_used: i as u32,
        min_delay_ns: -i,
        last_sync_ns: i,
        synced: true,
        local_clock: skewed_clock(),
    }
}

#[test]
fn readers_in_other_threads_see_every_published_model_whole_and_in_order() {
    let prefix = Prefix::new("seqlock");
    let publisher = ClockPublisher::create(&prefix.0, skewed_clock()).expect("publisher");
    publisher.publish(&numbered_model(1));
    let done = Arc::new(AtomicBool::new(false));
    let reads = Arc::new(AtomicU64::new(0));
    let readers: Vec<_> = (0..2)
        .map(|_| {
            let (name, done, reads) = (prefix.0.clone(), Arc::clone(&done), Arc::clone(&reads));
            thread::spawn(move || {
                let clock = FleetClock::open(&name).expect("reader");
                let mut last = 0;
                while !done.load(Ordering::Relaxed) {
                    // A writer publishing back to back can keep a reader out of every window
                    // for its whole retry budget on a loaded machine: that is a refusal, which
                    // is allowed; a torn or reordered model is not.
                    let model = match clock.model() {
                        Ok(model) => model,
                        Err(NotSynced::Torn) => continue,
                        Err(e) => panic!("model: {e}"),
                    };
                    assert_eq!(model, numbered_model(model.local_ref_ns), "torn read");
                    assert!(model.local_ref_ns >= last, "models went back in order");
                    last = model.local_ref_ns;
                    reads.fetch_add(1, Ordering::Relaxed);
                }
                last
            })
        })
        .collect();
    for i in 2..200_000 {
        publisher.publish(&numbered_model(i));
    }
    done.store(true, Ordering::Relaxed);
    for reader in readers {
        assert!(
            reader.join().expect("reader finished") > 1,
            "reader never saw an update"
        );
    }
    assert!(reads.load(Ordering::Relaxed) > 0);
}

#[test]
fn error_stays_inside_the_bound_after_convergence_on_a_wifi_like_link() {
    let rig = rig(
        "error_stays_inside_the_bound_after_convergence_on_a_wifi_like_link",
        LinkProfile::wifi(),
    );
    wait_for_sync(&rig);
    let mut last = i64::MIN;
    watch(
        &rig,
        Duration::from_secs(10),
        Duration::from_millis(20),
        &mut last,
    );
    let converged = watch(
        &rig,
        Duration::from_secs(10),
        Duration::from_millis(20),
        &mut last,
    );
    let p99 = p99_error_us(&converged);
    // Loose on purpose (debug build, shared machine); `flotilla bench clock` measures the figure.
    assert!(p99 < 500.0, "p99 error {p99} µs after convergence");
    // The drift estimate is within its own stated uncertainty (which is the bound's growth).
    let model = rig.clock().model().expect("model");
    let drift_error_ppm = (model.drift_ppm() - 40.0).abs();
    assert!(
        drift_error_ppm < 5.0 && drift_error_ppm * 1e3 <= model.bound_growth_ns_per_s,
        "drift off by {drift_error_ppm} ppm, uncertainty {} ns/s",
        model.bound_growth_ns_per_s
    );
    let (client, server) = rig.stop();
    let (client, server) = (client.expect("client ran"), server.expect("server ran"));
    assert!(
        client.accepted > 300 && server.probes_answered > 300,
        "{client:?} {server:?}"
    );
}

#[test]
fn error_on_an_asymmetric_link_is_the_hidden_asymmetry_and_stays_inside_the_bound() {
    let rig = rig(
        "error_on_an_asymmetric_link_is_the_hidden_asymmetry_and_stays_inside_the_bound",
        LinkProfile::asymmetric(),
    );
    wait_for_sync(&rig);
    let mut last = i64::MIN;
    watch(
        &rig,
        Duration::from_secs(3),
        Duration::from_millis(20),
        &mut last,
    );
    let converged = watch(
        &rig,
        Duration::from_secs(5),
        Duration::from_millis(20),
        &mut last,
    );
    // 2 ms out and 8 ms back look like an offset of half the difference.
    let mean_error =
        converged.iter().map(|r| r.error_ns as f64).sum::<f64>() / converged.len() as f64;
    assert!(
        (mean_error + 3e6).abs() < 0.3e6,
        "mean error {mean_error} ns, expected about -3 ms"
    );
}

#[test]
fn thirty_second_partition_is_held_over_inside_the_bound_and_reconverges() {
    let rig = rig(
        "thirty_second_partition_is_held_over_inside_the_bound_and_reconverges",
        LinkProfile::wifi(),
    );
    wait_for_sync(&rig);
    let mut last = i64::MIN;
    let before = watch(
        &rig,
        Duration::from_secs(10),
        Duration::from_millis(20),
        &mut last,
    );
    let bound_before = before.last().expect("readings").bound_ns;

    rig.relay().set_partitioned(true);
    let held = watch(
        &rig,
        Duration::from_secs(30),
        Duration::from_millis(50),
        &mut last,
    );
    let bound_held = held.last().expect("readings").bound_ns;
    assert!(
        bound_held > bound_before,
        "bound did not widen in holdover: {bound_before} -> {bound_held}"
    );
    assert!(rig.clock().status().expect("status").since_last_sync_s > 29.0);

    rig.relay().set_partitioned(false);
    watch(
        &rig,
        Duration::from_secs(5),
        Duration::from_millis(20),
        &mut last,
    );
    let after = watch(
        &rig,
        Duration::from_secs(5),
        Duration::from_millis(20),
        &mut last,
    );
    assert!(
        rig.clock().status().expect("status").since_last_sync_s < 1.0,
        "no samples after the partition"
    );
    assert!(
        after.last().expect("readings").bound_ns < bound_held,
        "bound did not shrink after the partition"
    );
    let p99 = p99_error_us(&after);
    assert!(p99 < 500.0, "p99 error {p99} µs after reconverging");
}
