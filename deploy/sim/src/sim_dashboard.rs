//! `flotilla sim --dashboard ADDR`: hands the run's hosts, pool and sites to the dashboard.

use std::net::SocketAddr;

use flotilla_physics::WorldConfig;

use super::hosts::Fleet;
use super::scenario::Scenario;
use super::Host;
use flotilla_dashboard::{SimDashboard, SimHost};

/// Serves the run's dashboard on `addr` and says where on `progress`.
pub(super) fn start(
    addr: SocketAddr,
    hosts: &[Host],
    fleet: &Fleet,
    scenario: &dyn Scenario,
    progress: &mut dyn std::io::Write,
) -> anyhow::Result<SimDashboard> {
    let pool = WorldConfig::default().pool;
    let hosts = hosts
        .iter()
        .map(|host| SimHost {
            host: host.name.clone(),
            prefix: host.prefix.clone(),
            tree: host.tree.clone(),
        })
        .collect();
    let dashboard = SimDashboard::start(
        addr,
        hosts,
        &fleet.central_host(),
        [pool.min_x, pool.min_y, pool.max_x, pool.max_y],
        scenario.marks().goals,
    )?;
    let _ = writeln!(progress, "dashboard on http://{}/", dashboard.addr());
    Ok(dashboard)
}
