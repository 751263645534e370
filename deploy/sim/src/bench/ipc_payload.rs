//! `flotilla bench ipc --payload 64,65536,1048576`: one-way latency by payload size, a Flotilla
//! byte topic beside raw iceoryx2 and zenoh over loopback TCP, measured in one run.
//!
//! The producer writes each message's bytes once, as a camera writes its image: the
//! shared-memory cases into a loaned sample (`BytesPublisher::send_with`, iceoryx2's loaned slice),
//! so nothing is copied after; zenoh into a buffer that `put` then copies and carries over TCP.
//! The clock starts before that write. The receiver, a thread of the same process, reads the
//! send time from the message's header where the message lies and answers with an 8-byte
//! acknowledgement, which paces the next message: latency is measured one way, on one monotonic
//! clock. Receivers block on their wake-up, or with `--busy-wait` poll without sleeping; the
//! process CPU time per message shows what each costs.

use std::time::{Duration, Instant};

use anyhow::Context as _;
use flotilla_transports::iceoryx2;
use flotilla_transports::iceoryx2::prelude::ipc;
use flotilla_transports::remote::{
    LinkConfig, LinkRole, RemotePublisher, RemoteSession, RemoteSubscriber,
};
use flotilla_transports::{BytesPublisher, BytesSubscriber, Deployment, TopicLimits, Wakeup};

use super::latency::{now_ns, Percentiles};
use super::raw_iceoryx2::{self, raw_error};

/// A message's header: its sequence number and the time its sending began (ns).
const HEADER: usize = 16;
/// The smallest payload: the header.
pub const MIN_PAYLOAD: usize = HEADER;
/// The largest payload a run accepts (64 MiB).
pub const MAX_PAYLOAD: usize = 64 << 20;
/// The sequence number that ends a receiver.
const STOP: u64 = u64::MAX;
/// The sequence number of zenoh's link probes, which a receiver answers once and then skips.
const PROBE: u64 = u64::MAX - 1;
/// How long a side waits for the other before the run fails.
const PATIENCE: Duration = Duration::from_secs(10);

/// One writer, one reader, two samples in flight: a paced stream needs no more, and it keeps the
/// shared-memory segments of 1 MiB messages small.
const PING_PONG: TopicLimits = TopicLimits {
    max_publishers: 1,
    max_subscribers: 1,
    subscriber_buffer: 2,
    history: 0,
    max_nodes: 4,
};

/// How the receivers wait for a message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Receive {
    /// Block on the transport's wake-up (an iceoryx2 event, zenoh's channel).
    Blocking,
    /// Poll without sleeping.
    BusyWait,
}

/// One transport at one size: its one-way latency and the CPU the process spent per message.
#[derive(Clone, Copy, Debug)]
pub struct Measured {
    /// From the start of the send to the receiver reading the header.
    pub latency: Percentiles,
    /// Process CPU time (sender, receiver and the transport's threads) per message and its
    /// acknowledgement.
    pub cpu_ns_per_message: u64,
}

/// The three transports at one payload size.
#[derive(Clone, Copy, Debug)]
pub struct PayloadFigures {
    /// Payload bytes per message.
    pub bytes: usize,
    /// Messages measured per transport (after the warm-up).
    pub rounds: usize,
    /// Flotilla's byte topic over iceoryx2.
    pub flotilla: Measured,
    /// iceoryx2's own slice publish-subscribe and event services.
    pub iceoryx2: Measured,
    /// Flotilla's zenoh session over loopback TCP.
    pub zenoh: Measured,
}

/// Messages for a payload: fewer for large ones, so a 1 MiB run stays within seconds.
pub fn rounds_for(bytes: usize, rounds: usize) -> usize {
    (rounds / (bytes / 65_536).max(1)).max(50)
}

/// Measures every transport at `bytes`.
pub fn measure(
    deployment: &Deployment,
    bytes: usize,
    rounds: usize,
    receive: Receive,
) -> anyhow::Result<PayloadFigures> {
    anyhow::ensure!(
        (MIN_PAYLOAD..=MAX_PAYLOAD).contains(&bytes),
        "a payload of {bytes} bytes is outside [{MIN_PAYLOAD}, {MAX_PAYLOAD}]"
    );
    let per_pass = (rounds / PASSES).max(10);
    let run = Run {
        bytes,
        warmup: (per_pass / 5).clamp(10, 200),
        rounds: per_pass,
        receive,
    };
    // The transports take turns in passes, so none alone pays for a burst of load on the shared
    // machine or for coming first.
    let (mut flotilla, mut iceoryx2, mut zenoh) =
        (Pass::default(), Pass::default(), Pass::default());
    for _ in 0..PASSES {
        flotilla.add(
            flotilla_bytes(deployment, run)
                .with_context(|| format!("flotilla topic, {bytes} bytes"))?,
        );
        iceoryx2.add(
            raw_iceoryx2(deployment, run)
                .with_context(|| format!("raw iceoryx2, {bytes} bytes"))?,
        );
        zenoh.add(zenoh_tcp(run).with_context(|| format!("zenoh, {bytes} bytes"))?);
    }
    Ok(PayloadFigures {
        bytes,
        rounds: per_pass * PASSES,
        flotilla: flotilla.measured()?,
        iceoryx2: iceoryx2.measured()?,
        zenoh: zenoh.measured()?,
    })
}

/// Passes per transport and size.
const PASSES: usize = 4;

/// What a transport's passes measured: one-way latencies, and the process CPU time of the
/// measured messages (the warm-ups and set-ups not counted).
#[derive(Default)]
struct Pass {
    latencies: Vec<u64>,
    cpu_ns: u64,
}

impl Pass {
    fn add(&mut self, other: Pass) {
        self.latencies.extend(other.latencies);
        self.cpu_ns += other.cpu_ns;
    }

    fn measured(self) -> anyhow::Result<Measured> {
        let messages = self.latencies.len().max(1) as u64;
        Ok(Measured {
            latency: Percentiles::of(self.latencies).context("no messages measured")?,
            cpu_ns_per_message: self.cpu_ns / messages,
        })
    }
}

/// What one transport's run sends.
#[derive(Clone, Copy, Debug)]
struct Run {
    bytes: usize,
    warmup: usize,
    rounds: usize,
    receive: Receive,
}

impl Run {
    /// The sender's loop, common to every transport: send a message stamped with the time its
    /// sending began, wait for its acknowledgement. Returns the process CPU time of the measured
    /// messages (the warm-up not counted), having sent the stop message whatever happened.
    fn send_all(
        &self,
        mut send: impl FnMut(u64, u64) -> anyhow::Result<()>,
        mut acknowledged: impl FnMut() -> anyhow::Result<u64>,
    ) -> anyhow::Result<u64> {
        let mut sent = || -> anyhow::Result<u64> {
            let mut cpu_start = process_cpu_ns();
            for seq in 0..(self.warmup + self.rounds) as u64 {
                if seq as usize == self.warmup {
                    cpu_start = process_cpu_ns();
                }
                send(seq, now_ns())?;
                while acknowledged()? != seq {}
            }
            Ok(process_cpu_ns().saturating_sub(cpu_start))
        };
        let cpu_ns = sent();
        send(STOP, now_ns())?;
        cpu_ns
    }

    /// The receiver's loop: take each message's header, note its latency after the warm-up, and
    /// acknowledge it, until the stop message.
    fn receive_all(
        &self,
        mut header: impl FnMut() -> anyhow::Result<(u64, u64)>,
        mut acknowledge: impl FnMut(u64) -> anyhow::Result<()>,
    ) -> anyhow::Result<Vec<u64>> {
        let mut latencies = Vec::with_capacity(self.rounds);
        loop {
            let (seq, sent_ns) = header()?;
            let arrived = now_ns();
            if seq == STOP {
                return Ok(latencies);
            }
            if seq as usize >= self.warmup {
                latencies.push(arrived.saturating_sub(sent_ns));
            }
            acknowledge(seq)?;
        }
    }

    /// Waits until `poll` yields, between polls either spinning or blocking in `block` (which
    /// may yield itself, as a channel's receive does).
    fn wait_for<T>(
        &self,
        mut poll: impl FnMut() -> anyhow::Result<Option<T>>,
        mut block: impl FnMut(Duration) -> anyhow::Result<Option<T>>,
    ) -> anyhow::Result<T> {
        let deadline = Instant::now() + PATIENCE;
        loop {
            if let Some(found) = poll()? {
                return Ok(found);
            }
            let left = deadline.saturating_duration_since(Instant::now());
            anyhow::ensure!(!left.is_zero(), "no message within {PATIENCE:?}");
            match self.receive {
                Receive::Blocking => {
                    if let Some(found) = block(left)? {
                        return Ok(found);
                    }
                }
                Receive::BusyWait => std::hint::spin_loop(),
            }
        }
    }
}

fn process_cpu_ns() -> u64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::ProcessCPUTime);
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}

fn stamp(payload: &mut [u8], seq: u64, sent_ns: u64) {
    payload[..8].copy_from_slice(&seq.to_le_bytes());
    payload[8..HEADER].copy_from_slice(&sent_ns.to_le_bytes());
}

fn header_of(payload: &[u8]) -> Option<(u64, u64)> {
    let seq = payload.get(..8)?.try_into().ok()?;
    let sent = payload.get(8..HEADER)?.try_into().ok()?;
    Some((u64::from_le_bytes(seq), u64::from_le_bytes(sent)))
}

fn ack_of(payload: &[u8]) -> Option<u64> {
    Some(u64::from_le_bytes(payload.get(..8)?.try_into().ok()?))
}

fn joined<T>(thread: std::thread::JoinHandle<anyhow::Result<T>>) -> anyhow::Result<T> {
    thread
        .join()
        .map_err(|_| anyhow::anyhow!("receiver thread panicked"))?
}

/// Blocks on a topic's wake-up; the next poll takes what woke it.
fn wake<T>(wakeup: &Wakeup, left: Duration) -> anyhow::Result<Option<T>> {
    wakeup
        .timed_wait(|_| {}, left)
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    Ok(None)
}

fn flotilla_bytes(deployment: &Deployment, run: Run) -> anyhow::Result<Pass> {
    let data = format!("flotilla/bench/{}/bytes{}", deployment.prefix(), run.bytes);
    let acks = format!("{data}/ack");
    let (receiver_deployment, receiver_data, receiver_acks) =
        (deployment.clone(), data.clone(), acks.clone());
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let receiver = std::thread::spawn(move || -> anyhow::Result<Vec<u64>> {
        let node = receiver_deployment.node("bench-receiver")?;
        let inbox = BytesSubscriber::open(&node, &receiver_data, PING_PONG)?;
        let outbox = BytesPublisher::open(&node, &receiver_acks, PING_PONG, 8)?;
        let _ = ready_tx.send(());
        run.receive_all(
            || {
                run.wait_for(
                    || Ok(inbox.try_recv_with(header_of)?.flatten()),
                    |left| wake(inbox.wakeup(), left),
                )
            },
            |seq| Ok(outbox.send(&seq.to_le_bytes())?),
        )
    });
    let node = deployment.node("bench-sender")?;
    let outbox = BytesPublisher::open(&node, &data, PING_PONG, run.bytes)?;
    let inbox = BytesSubscriber::open(&node, &acks, PING_PONG)?;
    ready_rx
        .recv_timeout(PATIENCE)
        .context("receiver thread did not start")?;
    let cpu_ns = run.send_all(
        |seq, sent_ns| Ok(outbox.send_with(run.bytes, |payload| stamp(payload, seq, sent_ns))?),
        || {
            run.wait_for(
                || Ok(inbox.try_recv_with(ack_of)?.flatten()),
                |left| wake(inbox.wakeup(), left),
            )
        },
    );
    let latencies = joined(receiver)?;
    Ok(Pass {
        latencies,
        cpu_ns: cpu_ns?,
    })
}

/// One side of the raw iceoryx2 run over slices: what it sends on and what it waits on.
struct RawSlicePorts {
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, [u8], ()>,
    notifier: iceoryx2::port::notifier::Notifier<ipc::Service>,
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, [u8], ()>,
    listener: iceoryx2::port::listener::Listener<ipc::Service>,
}

impl RawSlicePorts {
    /// Written directly against iceoryx2's API, with the limits the Flotilla case uses.
    fn open(
        config: &iceoryx2::config::Config,
        send: &str,
        receive: &str,
        bytes: usize,
    ) -> anyhow::Result<(iceoryx2::node::Node<ipc::Service>, Self)> {
        let node = raw_iceoryx2::node(config)?;
        let pubsub = |n: &str| {
            node.service_builder(&raw_iceoryx2::service_name(n)?)
                .publish_subscribe::<[u8]>()
                .max_publishers(PING_PONG.max_publishers)
                .max_subscribers(PING_PONG.max_subscribers)
                .subscriber_max_buffer_size(PING_PONG.subscriber_buffer)
                .history_size(PING_PONG.history)
                .max_nodes(PING_PONG.max_nodes)
                .open_or_create()
                .map_err(raw_error)
        };
        let (notifier, listener) = raw_iceoryx2::wake_ports(&node, send, receive)?;
        let ports = RawSlicePorts {
            publisher: pubsub(send)?
                .publisher_builder()
                .initial_max_slice_len(bytes)
                .create()
                .map_err(raw_error)?,
            notifier,
            subscriber: pubsub(receive)?
                .subscriber_builder()
                .create()
                .map_err(raw_error)?,
            listener,
        };
        Ok((node, ports))
    }

    /// Loans `bytes` zeroed, lets `fill` write them in place, sends and wakes the reader.
    fn send_with(&self, bytes: usize, fill: impl FnOnce(&mut [u8])) -> anyhow::Result<()> {
        let mut sample = self
            .publisher
            .loan_slice_uninit(bytes)
            .map_err(raw_error)?
            .write_from_fn(|_| 0);
        fill(sample.payload_mut());
        sample.send().map_err(raw_error)?;
        self.notifier.notify().map_err(raw_error)?;
        Ok(())
    }

    fn take<T>(&self, read: impl FnOnce(&[u8]) -> Option<T>) -> anyhow::Result<Option<T>> {
        let sample = self.subscriber.receive().map_err(raw_error)?;
        Ok(sample.and_then(|sample| read(sample.payload())))
    }

    /// Blocks on the event; the next poll takes what woke it.
    fn wake<T>(&self, left: Duration) -> anyhow::Result<Option<T>> {
        self.listener.timed_wait(|_| {}, left).map_err(raw_error)?;
        Ok(None)
    }
}

fn raw_iceoryx2(deployment: &Deployment, run: Run) -> anyhow::Result<Pass> {
    let data = format!("raw/bench/{}/bytes{}", deployment.prefix(), run.bytes);
    let acks = format!("{data}/ack");
    let config = deployment.iceoryx2_config().clone();
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let (receiver_config, receiver_data, receiver_acks) =
        (config.clone(), data.clone(), acks.clone());
    let receiver = std::thread::spawn(move || -> anyhow::Result<Vec<u64>> {
        let (_node, ports) =
            RawSlicePorts::open(&receiver_config, &receiver_acks, &receiver_data, 8)?;
        let _ = ready_tx.send(());
        run.receive_all(
            || run.wait_for(|| ports.take(header_of), |left| ports.wake(left)),
            |seq| ports.send_with(8, |ack| ack.copy_from_slice(&seq.to_le_bytes())),
        )
    });
    ready_rx
        .recv_timeout(PATIENCE)
        .context("receiver thread did not start")?;
    let (_node, ports) = RawSlicePorts::open(&config, &data, &acks, run.bytes)?;
    let cpu_ns = run.send_all(
        |seq, sent_ns| ports.send_with(run.bytes, |payload| stamp(payload, seq, sent_ns)),
        || run.wait_for(|| ports.take(ack_of), |left| ports.wake(left)),
    );
    let latencies = joined(receiver)?;
    Ok(Pass {
        latencies,
        cpu_ns: cpu_ns?,
    })
}

/// Two zenoh peers linked over loopback TCP: the client puts on `<key>/ping` and hears
/// `<key>/pong`, the server the other way round.
pub struct ZenohPair {
    /// The client's publisher of pings.
    pub client_out: RemotePublisher,
    /// The client's subscriber of pongs.
    pub client_in: RemoteSubscriber,
    /// The server's subscriber of pings.
    pub server_in: RemoteSubscriber,
    /// The server's publisher of pongs.
    pub server_out: RemotePublisher,
    /// The sessions, kept open as long as the ports.
    pub sessions: (RemoteSession, RemoteSession),
}

impl ZenohPair {
    /// Opens two peer sessions, the server listening on a free loopback port.
    pub fn open(key: &str) -> anyhow::Result<ZenohPair> {
        let port = std::net::TcpListener::bind("127.0.0.1:0")?
            .local_addr()?
            .port();
        let endpoint = format!("tcp/127.0.0.1:{port}");
        let server = RemoteSession::open(&LinkConfig {
            role: LinkRole::Peer,
            listen: vec![endpoint.clone()],
            connect: vec![],
            tls: None,
        })?;
        let client = RemoteSession::open(&LinkConfig {
            role: LinkRole::Peer,
            listen: vec![],
            connect: vec![endpoint],
            tls: None,
        })?;
        Ok(ZenohPair {
            client_out: client.publisher(&format!("{key}/ping"))?,
            client_in: client.subscriber(&format!("{key}/pong"))?,
            server_in: server.subscriber(&format!("{key}/ping"))?,
            server_out: server.publisher(&format!("{key}/pong"))?,
            sessions: (server, client),
        })
    }
}

fn zenoh_tcp(run: Run) -> anyhow::Result<Pass> {
    let ZenohPair {
        client_out,
        client_in,
        server_in,
        server_out,
        sessions: _sessions,
    } = ZenohPair::open(&format!(
        "flotilla/bench/{}/bytes{}",
        std::process::id(),
        run.bytes
    ))?;
    let next = move |subscriber: &RemoteSubscriber| {
        run.wait_for(
            || Ok(subscriber.try_recv()?.map(|(_, payload)| payload)),
            |left| Ok(subscriber.recv_timeout(left)?.map(|(_, payload)| payload)),
        )
    };
    // The sessions see each other once a probe is acknowledged.
    let receiver = std::thread::spawn(move || -> anyhow::Result<Vec<u64>> {
        let probe = next(&server_in)?;
        server_out.put(&probe[..8])?;
        run.receive_all(
            || loop {
                let payload = next(&server_in)?;
                let header = header_of(&payload).context("a message shorter than its header")?;
                if header.0 != PROBE {
                    return Ok(header);
                }
            },
            |seq| Ok(server_out.put(&seq.to_le_bytes())?),
        )
    });
    let mut buffer = vec![0u8; run.bytes];
    stamp(&mut buffer, PROBE, 0);
    let linked = (0..100).any(|_| {
        client_out.put(&buffer).is_ok()
            && matches!(
                client_in.recv_timeout(Duration::from_millis(100)),
                Ok(Some(_))
            )
    });
    if !linked {
        stamp(&mut buffer, STOP, 0);
        let _ = client_out.put(&buffer);
        let _ = joined(receiver);
        anyhow::bail!("zenoh sessions did not connect");
    }
    while client_in.try_recv()?.is_some() {}
    let cpu_ns = run.send_all(
        |seq, sent_ns| {
            // The producer writes its bytes once, as into a loan; `put` copies them.
            buffer.fill(0);
            stamp(&mut buffer, seq, sent_ns);
            Ok(client_out.put(&buffer)?)
        },
        || ack_of(&next(&client_in)?).context("an acknowledgement shorter than 8 bytes"),
    );
    let latencies = joined(receiver)?;
    Ok(Pass {
        latencies,
        cpu_ns: cpu_ns?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn large_payloads_get_fewer_rounds_but_never_fewer_than_fifty() {
        assert_eq!(rounds_for(64, 5000), 5000);
        assert_eq!(rounds_for(65_536, 5000), 5000);
        assert_eq!(rounds_for(1 << 20, 5000), 312);
        assert_eq!(rounds_for(64 << 20, 5000), 50);
    }

    #[test]
    fn a_message_carries_its_sequence_number_and_send_time_in_its_header() {
        let mut payload = vec![0u8; 64];
        stamp(&mut payload, 0x0102_0304_0506_0708, 42);
        assert_eq!(header_of(&payload), Some((0x0102_0304_0506_0708, 42)));
        assert_eq!(header_of(&payload[..15]), None);
        assert_eq!(ack_of(&payload), Some(0x0102_0304_0506_0708));
    }

    #[test]
    fn every_transport_delivers_a_measured_stream_at_each_size() {
        let deployment = Deployment::new(&format!("tbenchpayload{}", std::process::id())).unwrap();
        for bytes in [MIN_PAYLOAD, 1 << 20] {
            // Four passes of at least ten messages each.
            let figures = measure(&deployment, bytes, 20, Receive::Blocking).unwrap();
            assert_eq!(figures.rounds, 40);
            for measured in [figures.flotilla, figures.iceoryx2, figures.zenoh] {
                assert_eq!(measured.latency.samples, 40, "{bytes} bytes: {figures:?}");
                assert!(measured.latency.p50_ns > 0);
            }
        }
        assert!(measure(&deployment, MIN_PAYLOAD - 1, 20, Receive::Blocking).is_err());
        deployment.remove_files().unwrap();
    }
}
