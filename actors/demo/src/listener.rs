//! Logs the ticks it receives, with the publisher's pid, so a test or a user sees a killed
//! ticker's replacement arrive.

use flotilla_messages::demo::{tick_report_topic, tick_topic, Tick, TickReport};
use flotilla_runtime::{Actor, ActorError, Context, Flow, Setup, Wake};
use flotilla_transports::{EncodedSubscriber, Subscriber};

/// Command-line arguments of the listener actor.
#[derive(Debug, Clone, clap::Args)]
pub struct ListenerArgs {
    /// Log every n-th tick (1 = every tick).
    #[arg(long, default_value_t = 10)]
    pub log_every: u64,
    /// Also listen for encoded reports on this topic (from another host, through the gateway).
    #[arg(long)]
    pub report_topic: Option<String>,
}

/// Logs the ticks it receives (every n-th, and whenever the publisher changes) and, optionally, the
/// encoded tick reports bridged from another host.
pub struct Listener {
    ticks: Subscriber<Tick>,
    reports: Option<EncodedSubscriber<TickReport>>,
    log_every: u64,
    received: u64,
    last_pid: u32,
}

impl Listener {
    /// Subscribes to the tick topic and, when `args.report_topic` is set, to that encoded report
    /// topic.
    pub fn build(setup: &mut Setup<'_>, args: &ListenerArgs) -> Result<Self, ActorError> {
        let reports = match &args.report_topic {
            Some(name) => Some(setup.subscribe_encoded(&tick_report_topic(name))?),
            None => None,
        };
        Ok(Self {
            ticks: setup.subscribe(&tick_topic())?,
            reports,
            log_every: args.log_every.max(1),
            received: 0,
            last_pid: 0,
        })
    }
}

impl Actor for Listener {
    fn on_wake(&mut self, _ctx: &mut Context<'_>, _wake: Wake) -> Result<Flow, ActorError> {
        while let Some(tick) = self.ticks.try_recv()? {
            self.received += 1;
            if tick.publisher_pid != self.last_pid {
                tracing::info!(target: "flotilla::listener", pid = tick.publisher_pid, seq = tick.seq, "new publisher");
                self.last_pid = tick.publisher_pid;
            }
            if self.received.is_multiple_of(self.log_every) {
                tracing::info!(target: "flotilla::listener", seq = tick.seq, pid = tick.publisher_pid, received = self.received, "tick");
            }
        }
        if let Some(reports) = &self.reports {
            while let Some(report) = reports.next()? {
                tracing::info!(
                    target: "flotilla::listener",
                    host = %report.host, seq = report.seq, pid = report.publisher_pid, "report"
                );
            }
        }
        Ok(Flow::Continue)
    }
}
