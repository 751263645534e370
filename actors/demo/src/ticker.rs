//! Publishes a tick every period, locally and (optionally) as a report for other hosts.

use std::time::Duration;

use flotilla_messages::demo::{tick_report_topic, tick_topic, Tick, TickReport};
use flotilla_runtime::{Actor, ActorError, Context, Flow, Setup, Wake};
use flotilla_transports::{EncodedPublisher, Publisher};

/// Command-line arguments of the ticker actor.
#[derive(Debug, Clone, clap::Args)]
pub struct TickerArgs {
    /// Time between ticks (ms); 0 is taken as 1.
    #[arg(long, default_value_t = 100)]
    pub period_ms: u64,
    /// Also publish each tick as an encoded report on this topic (bridged to other hosts).
    #[arg(long)]
    pub report_topic: Option<String>,
}

/// Publishes a numbered tick every period and, optionally, each tick as an encoded report for other
/// hosts.
pub struct Ticker {
    seq: u64,
    ticks: Publisher<Tick>,
    reports: Option<EncodedPublisher<TickReport>>,
    host: String,
}

impl Ticker {
    /// Opens the tick topic (and the report topic, when asked) and schedules a wake every
    /// `args.period_ms`.
    pub fn build(setup: &mut Setup<'_>, args: &TickerArgs) -> Result<Self, ActorError> {
        setup.every(Duration::from_millis(args.period_ms.max(1)));
        let reports = match &args.report_topic {
            Some(name) => Some(setup.publish_encoded(&tick_report_topic(name))?),
            None => None,
        };
        Ok(Self {
            seq: 0,
            ticks: setup.publish(&tick_topic())?,
            reports,
            host: setup.env().host.clone(),
        })
    }
}

impl Actor for Ticker {
    fn on_wake(&mut self, _ctx: &mut Context<'_>, _wake: Wake) -> Result<Flow, ActorError> {
        self.seq += 1;
        let pid = std::process::id();
        let tick = Tick {
            seq: self.seq,
            sent_ns: crate::monotonic_ns(),
            publisher_pid: pid,
            _pad: 0,
        };
        if let Err(e) = self.ticks.send(tick) {
            tracing::warn!(target: "flotilla::ticker", error = %e, "tick not sent");
        }
        if let Some(reports) = self.reports.as_mut() {
            let report = TickReport {
                host: self.host.clone(),
                seq: self.seq,
                publisher_pid: pid,
            };
            if let Err(e) = reports.send(&report) {
                tracing::warn!(target: "flotilla::ticker", error = %e, "report not sent");
            }
        }
        if self.seq % 50 == 1 {
            tracing::info!(target: "flotilla::ticker", seq = self.seq, "ticking");
        }
        Ok(Flow::Continue)
    }
}
