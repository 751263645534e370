//! A host's fleet-clock model as one JSON object, as `flotilla clock status --json` prints it and
//! the control plane's `clock` request answers it.

use flotilla_clock::ClockStatus;

/// The clock model read under `prefix`, as JSON; the figures that need a sync are `null` until
/// the client has synced.
pub fn clock_entry(prefix: &str, status: &ClockStatus) -> serde_json::Value {
    let synced = status.synced;
    serde_json::json!({
        "prefix": prefix,
        "path": status.path,
        "synced": synced,
        "client_running": status.publisher_running,
        "offset_ns": synced.then_some(status.offset_ns),
        "drift_ppm": synced.then_some(status.drift_ppm),
        "bound_ns": synced.then_some(status.bound_ns),
        "samples_used": status.samples_used,
        "min_delay_ns": synced.then_some(status.min_delay_ns),
        "since_last_sync_s": synced.then_some(status.since_last_sync_s),
    })
}
