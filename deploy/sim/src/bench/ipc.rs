//! `flotilla bench ipc`: one-way latency of a Flotilla local topic beside raw iceoryx2, zenoh over
//! loopback TCP and a UDP loopback socket, measured in one run. With `--payload`, the same by
//! payload size (`ipc_payload`).
//!
//! Every transport runs the same ping-pong between two threads that block while waiting (no
//! spinning): one-way latency is half the round trip. The Flotilla and raw iceoryx2 cases both
//! wake the receiver through an iceoryx2 event, so the ratio is the cost of Flotilla's typed layer.

use std::io::Write;
use std::net::UdpSocket;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context as _;
use flotilla_messages::demo::Tick;
use flotilla_transports::iceoryx2;
use flotilla_transports::iceoryx2::prelude::ipc;
use flotilla_transports::{Deployment, Publisher, Subscriber, Topic, TopicLimits};

use super::ipc_payload::{self, PayloadFigures, Receive, ZenohPair};
use super::latency::{now_ns, Percentiles};
use super::raw_iceoryx2::{self, raw_error};

#[derive(clap::Args)]
pub struct Args {
    /// Round trips per transport (per size with `--payload`: fewer above 64 KiB).
    #[arg(long, default_value_t = 5000)]
    pub rounds: usize,
    #[arg(long)]
    pub json: bool,
    /// Payload sizes in bytes, comma-separated (16 bytes to 64 MiB): byte topics by size instead
    /// of the 32-byte typed message.
    #[arg(long, value_delimiter = ',', num_args = 1..)]
    pub payload: Vec<usize>,
    /// With `--payload`: receivers poll without sleeping instead of blocking on their wake-up.
    #[arg(long, requires = "payload")]
    pub busy_wait: bool,
}

const WARMUP: usize = 200;
const PASSES: usize = 4;
const STOP: u64 = u64::MAX;

pub fn run(args: Args, out: &mut dyn Write) -> anyhow::Result<ExitCode> {
    let prefix = format!("benchipc{}", std::process::id());
    let deployment = Deployment::new(&prefix)?;
    let rounds = args.rounds.max(10);
    if !args.payload.is_empty() {
        let receive = if args.busy_wait {
            Receive::BusyWait
        } else {
            Receive::Blocking
        };
        let figures = by_payload(&deployment, &args.payload, rounds, receive);
        let _ = deployment.remove_files();
        print_payloads(&figures?, receive, args.json, out)?;
        return Ok(ExitCode::SUCCESS);
    }
    // The two shared-memory cases alternate in passes, so neither alone pays for a cold start or
    // a burst of load on the shared machine.
    let (mut flotilla, mut iceoryx2) = (Vec::new(), Vec::new());
    for _ in 0..PASSES {
        flotilla.extend(flotilla_topic(&deployment, rounds / PASSES).context("flotilla topic")?);
        iceoryx2.extend(raw_iceoryx2(&deployment, rounds / PASSES).context("raw iceoryx2")?);
    }
    let flotilla = summarize(flotilla)?;
    let iceoryx2 = summarize(iceoryx2)?;
    let zenoh = summarize(zenoh_tcp((rounds / 4).max(10)).context("zenoh")?)?;
    let udp = summarize(udp_loopback(rounds).context("udp")?)?;
    let _ = deployment.remove_files();

    let ratio = |a: u64, b: u64| a as f64 / b.max(1) as f64;
    writeln!(
        out,
        "one-way latency, {rounds} round trips each (zenoh {}), half the round trip",
        zenoh.samples
    )?;
    writeln!(out, "{:<22} {:>10} {:>10}", "transport", "p50 µs", "p99 µs")?;
    for (name, p) in [
        ("flotilla topic", flotilla),
        ("raw iceoryx2", iceoryx2),
        ("zenoh tcp loopback", zenoh),
        ("udp loopback", udp),
    ] {
        writeln!(
            out,
            "{name:<22} {:>10.2} {:>10.2}",
            p.p50_ns as f64 / 1e3,
            p.p99_ns as f64 / 1e3
        )?;
    }
    writeln!(out,
        "flotilla / iceoryx2: p50 {:.2}x, p99 {:.2}x (target <= 1.2x); zenoh / flotilla: p50 {:.1}x (target >= 20x); udp / flotilla: p50 {:.1}x",
        ratio(flotilla.p50_ns, iceoryx2.p50_ns),
        ratio(flotilla.p99_ns, iceoryx2.p99_ns),
        ratio(zenoh.p50_ns, flotilla.p50_ns),
        ratio(udp.p50_ns, flotilla.p50_ns),
    )?;
    if args.json {
        writeln!(
            out,
            "{}",
            serde_json::json!({
                "rounds": rounds,
                "flotilla_p50_ns": flotilla.p50_ns, "flotilla_p99_ns": flotilla.p99_ns,
                "iceoryx2_p50_ns": iceoryx2.p50_ns, "iceoryx2_p99_ns": iceoryx2.p99_ns,
                "zenoh_p50_ns": zenoh.p50_ns, "zenoh_p99_ns": zenoh.p99_ns,
                "udp_p50_ns": udp.p50_ns, "udp_p99_ns": udp.p99_ns,
                "flotilla_vs_iceoryx2_p50": ratio(flotilla.p50_ns, iceoryx2.p50_ns),
                "flotilla_vs_iceoryx2_p99": ratio(flotilla.p99_ns, iceoryx2.p99_ns),
                "zenoh_vs_flotilla_p50": ratio(zenoh.p50_ns, flotilla.p50_ns),
            })
        )?;
    }
    Ok(ExitCode::SUCCESS)
}

fn by_payload(
    deployment: &Deployment,
    sizes: &[usize],
    rounds: usize,
    receive: Receive,
) -> anyhow::Result<Vec<PayloadFigures>> {
    let range = ipc_payload::MIN_PAYLOAD..=ipc_payload::MAX_PAYLOAD;
    if let Some(bad) = sizes.iter().find(|bytes| !range.contains(bytes)) {
        anyhow::bail!(
            "--payload {bad}: a payload must be {} to {} bytes",
            range.start(),
            range.end()
        );
    }
    sizes
        .iter()
        .map(|&bytes| {
            ipc_payload::measure(
                deployment,
                bytes,
                ipc_payload::rounds_for(bytes, rounds),
                receive,
            )
        })
        .collect()
}

fn print_payloads(
    figures: &[PayloadFigures],
    receive: Receive,
    json: bool,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    let mode = match receive {
        Receive::Blocking => "blocking",
        Receive::BusyWait => "busy-wait",
    };
    let ratio = |a: u64, b: u64| a as f64 / b.max(1) as f64;
    let us = |ns: u64| ns as f64 / 1e3;
    writeln!(
        out,
        "one-way latency by payload (send begun to header read, one clock), receivers {mode}; cpu = process CPU per message and its acknowledgement"
    )?;
    writeln!(
        out,
        "{:>9} {:>6} | {:>19} | {:>19} | {:>19} | {:>15} | {:>12}",
        "bytes",
        "rounds",
        "flotilla p50/p99 µs",
        "iceoryx2 p50/p99 µs",
        "zenoh p50/p99 µs",
        "fl/ice p50 p99",
        "zenoh/fl p50"
    )?;
    for f in figures {
        let (fl, ice, zen) = (f.flotilla.latency, f.iceoryx2.latency, f.zenoh.latency);
        writeln!(
            out,
            "{:>9} {:>6} | {:>9.1} {:>9.1} | {:>9.1} {:>9.1} | {:>9.1} {:>9.1} | {:>6.2}x {:>6.2}x | {:>11.1}x",
            f.bytes,
            f.rounds,
            us(fl.p50_ns),
            us(fl.p99_ns),
            us(ice.p50_ns),
            us(ice.p99_ns),
            us(zen.p50_ns),
            us(zen.p99_ns),
            ratio(fl.p50_ns, ice.p50_ns),
            ratio(fl.p99_ns, ice.p99_ns),
            ratio(zen.p50_ns, fl.p50_ns),
        )?;
        writeln!(
            out,
            "{:>16} | cpu {:>12.1} µs | cpu {:>12.1} µs | cpu {:>12.1} µs |",
            "",
            us(f.flotilla.cpu_ns_per_message),
            us(f.iceoryx2.cpu_ns_per_message),
            us(f.zenoh.cpu_ns_per_message),
        )?;
    }
    writeln!(
        out,
        "targets: flotilla within 1.2x of iceoryx2 at p50 and p99; zenoh at least 20x flotilla at 1 MiB"
    )?;
    if json {
        let payloads: Vec<serde_json::Value> = figures
            .iter()
            .map(|f| {
                serde_json::json!({
                    "bytes": f.bytes,
                    "rounds": f.rounds,
                    "flotilla_p50_ns": f.flotilla.latency.p50_ns,
                    "flotilla_p99_ns": f.flotilla.latency.p99_ns,
                    "iceoryx2_p50_ns": f.iceoryx2.latency.p50_ns,
                    "iceoryx2_p99_ns": f.iceoryx2.latency.p99_ns,
                    "zenoh_p50_ns": f.zenoh.latency.p50_ns,
                    "zenoh_p99_ns": f.zenoh.latency.p99_ns,
                    "flotilla_cpu_ns_per_message": f.flotilla.cpu_ns_per_message,
                    "iceoryx2_cpu_ns_per_message": f.iceoryx2.cpu_ns_per_message,
                    "zenoh_cpu_ns_per_message": f.zenoh.cpu_ns_per_message,
                    "flotilla_vs_iceoryx2_p50": ratio(f.flotilla.latency.p50_ns, f.iceoryx2.latency.p50_ns),
                    "flotilla_vs_iceoryx2_p99": ratio(f.flotilla.latency.p99_ns, f.iceoryx2.latency.p99_ns),
                    "zenoh_vs_flotilla_p50": ratio(f.zenoh.latency.p50_ns, f.flotilla.latency.p50_ns),
                })
            })
            .collect();
        writeln!(
            out,
            "{}",
            serde_json::json!({ "receive": mode, "payloads": payloads })
        )?;
    }
    Ok(())
}

fn summarize(samples: Vec<u64>) -> anyhow::Result<Percentiles> {
    Percentiles::of(samples).context("no samples")
}

fn tick(seq: u64) -> Tick {
    Tick {
        seq,
        sent_ns: now_ns(),
        publisher_pid: 0,
        _pad: 0,
    }
}

fn flotilla_topic(deployment: &Deployment, rounds: usize) -> anyhow::Result<Vec<u64>> {
    let ping = Topic::<Tick>::new(
        format!("flotilla/bench/{}/ping", deployment.prefix()),
        TopicLimits::STATE,
    );
    let pong = Topic::<Tick>::new(
        format!("flotilla/bench/{}/pong", deployment.prefix()),
        TopicLimits::STATE,
    );
    let echo_deployment = deployment.clone();
    let (echo_ping, echo_pong) = (ping.clone(), pong.clone());
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let echo = std::thread::spawn(move || -> anyhow::Result<()> {
        let node = echo_deployment.node("bench-echo")?;
        let inbox = Subscriber::open(&node, &echo_ping)?;
        let outbox = Publisher::open(&node, &echo_pong)?;
        let _ = ready_tx.send(());
        loop {
            inbox
                .wakeup()
                .blocking_wait(|_| {})
                .map_err(|e| anyhow::anyhow!("{e:?}"))?;
            while let Some(sample) = inbox.try_recv()? {
                let message = *sample;
                outbox.send(message).map_err(|e| anyhow::anyhow!("{e}"))?;
                if message.seq == STOP {
                    return Ok(());
                }
            }
        }
    });
    let node = deployment.node("bench-ping")?;
    let outbox = Publisher::open(&node, &ping)?;
    let inbox = Subscriber::open(&node, &pong)?;
    ready_rx
        .recv_timeout(Duration::from_secs(10))
        .context("echo thread did not start")?;
    let mut samples = Vec::with_capacity(rounds);
    for seq in 0..(WARMUP + rounds) as u64 {
        let sent = tick(seq);
        outbox.send(sent).map_err(|e| anyhow::anyhow!("{e}"))?;
        'wait: loop {
            inbox
                .wakeup()
                .timed_wait(|_| {}, Duration::from_secs(5))
                .map_err(|e| anyhow::anyhow!("{e:?}"))?;
            while let Some(sample) = inbox.try_recv()? {
                if sample.seq == seq {
                    break 'wait;
                }
            }
        }
        if seq as usize >= WARMUP {
            samples.push((now_ns() - sent.sent_ns) / 2);
        }
    }
    outbox
        .send(tick(STOP))
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    echo.join()
        .map_err(|_| anyhow::anyhow!("echo thread panicked"))??;
    Ok(samples)
}

/// One side of the raw iceoryx2 ping-pong: what it sends on and what it waits on.
struct RawPorts {
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, Tick, ()>,
    notifier: iceoryx2::port::notifier::Notifier<ipc::Service>,
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, Tick, ()>,
    listener: iceoryx2::port::listener::Listener<ipc::Service>,
}

impl RawPorts {
    /// Written directly against iceoryx2's API: a pub-sub and an event service per direction.
    fn open(
        config: &iceoryx2::config::Config,
        send: &str,
        receive: &str,
    ) -> anyhow::Result<(iceoryx2::node::Node<ipc::Service>, Self)> {
        let node = raw_iceoryx2::node(config)?;
        let pubsub = |n: &str| {
            node.service_builder(&raw_iceoryx2::service_name(n)?)
                .publish_subscribe::<Tick>()
                .open_or_create()
                .map_err(raw_error)
        };
        let (notifier, listener) = raw_iceoryx2::wake_ports(&node, send, receive)?;
        let ports = RawPorts {
            publisher: pubsub(send)?
                .publisher_builder()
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

    fn send(&self, message: Tick) -> anyhow::Result<()> {
        self.publisher
            .loan_uninit()
            .map_err(raw_error)?
            .write_payload(message)
            .send()
            .map_err(raw_error)?;
        self.notifier.notify().map_err(raw_error)?;
        Ok(())
    }
}

fn raw_iceoryx2(deployment: &Deployment, rounds: usize) -> anyhow::Result<Vec<u64>> {
    let ping = format!("raw/bench/{}/ping", deployment.prefix());
    let pong = format!("raw/bench/{}/pong", deployment.prefix());
    let config = deployment.iceoryx2_config().clone();
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let (echo_config, echo_ping, echo_pong) = (config.clone(), ping.clone(), pong.clone());
    let echo = std::thread::spawn(move || -> anyhow::Result<()> {
        let (_node, ports) = RawPorts::open(&echo_config, &echo_pong, &echo_ping)?;
        let _ = ready_tx.send(());
        loop {
            ports.listener.blocking_wait(|_| {}).map_err(raw_error)?;
            while let Some(sample) = ports.subscriber.receive().map_err(raw_error)? {
                let message = *sample;
                ports.send(message)?;
                if message.seq == STOP {
                    return Ok(());
                }
            }
        }
    });
    ready_rx
        .recv_timeout(Duration::from_secs(10))
        .context("echo thread did not start")?;
    let (_node, ports) = RawPorts::open(&config, &ping, &pong)?;
    let mut samples = Vec::with_capacity(rounds);
    for seq in 0..(WARMUP + rounds) as u64 {
        let sent = tick(seq);
        ports.send(sent)?;
        'wait: loop {
            ports
                .listener
                .timed_wait(|_| {}, Duration::from_secs(5))
                .map_err(raw_error)?;
            while let Some(sample) = ports.subscriber.receive().map_err(raw_error)? {
                if sample.seq == seq {
                    break 'wait;
                }
            }
        }
        if seq as usize >= WARMUP {
            samples.push((now_ns() - sent.sent_ns) / 2);
        }
    }
    ports.send(tick(STOP))?;
    echo.join()
        .map_err(|_| anyhow::anyhow!("echo thread panicked"))??;
    Ok(samples)
}

fn zenoh_tcp(rounds: usize) -> anyhow::Result<Vec<u64>> {
    let ZenohPair {
        client_out,
        client_in,
        server_in,
        server_out,
        sessions: _sessions,
    } = ZenohPair::open(&format!("flotilla/bench/{}", std::process::id()))?;
    let echo = std::thread::spawn(move || -> anyhow::Result<()> {
        loop {
            let Some((_, bytes)) = server_in.recv_timeout(Duration::from_secs(20))? else {
                anyhow::bail!("echo timed out")
            };
            server_out.put(&bytes)?;
            if bytes == STOP.to_le_bytes() {
                return Ok(());
            }
        }
    });
    // Wait until the two sessions see each other.
    let mut linked = false;
    for _ in 0..100 {
        client_out.put(&0u64.to_le_bytes())?;
        if client_in
            .recv_timeout(Duration::from_millis(100))?
            .is_some()
        {
            linked = true;
            break;
        }
    }
    anyhow::ensure!(linked, "zenoh sessions did not connect");
    while client_in.try_recv()?.is_some() {}
    let mut samples = Vec::with_capacity(rounds);
    for seq in 1..=(WARMUP + rounds) as u64 {
        let start = now_ns();
        client_out.put(&seq.to_le_bytes())?;
        loop {
            let Some((_, bytes)) = client_in.recv_timeout(Duration::from_secs(5))? else {
                anyhow::bail!("zenoh pong timed out")
            };
            if bytes == seq.to_le_bytes() {
                break;
            }
        }
        if seq as usize > WARMUP {
            samples.push((now_ns() - start) / 2);
        }
    }
    client_out.put(&STOP.to_le_bytes())?;
    echo.join()
        .map_err(|_| anyhow::anyhow!("echo thread panicked"))??;
    Ok(samples)
}

fn udp_loopback(rounds: usize) -> anyhow::Result<Vec<u64>> {
    let server = UdpSocket::bind("127.0.0.1:0")?;
    let client = UdpSocket::bind("127.0.0.1:0")?;
    client.connect(server.local_addr()?)?;
    client.set_read_timeout(Some(Duration::from_secs(5)))?;
    server.set_read_timeout(Some(Duration::from_secs(20)))?;
    let echo = std::thread::spawn(move || -> anyhow::Result<()> {
        let mut buf = [0u8; 64];
        loop {
            let (n, from) = server.recv_from(&mut buf)?;
            server.send_to(&buf[..n], from)?;
            if buf[..n] == STOP.to_le_bytes() {
                return Ok(());
            }
        }
    });
    let mut samples = Vec::with_capacity(rounds);
    let mut buf = [0u8; 64];
    for seq in 0..(WARMUP + rounds) as u64 {
        let start = now_ns();
        client.send(&seq.to_le_bytes())?;
        let n = client.recv(&mut buf)?;
        anyhow::ensure!(buf[..n] == seq.to_le_bytes(), "udp echo out of order");
        if seq as usize >= WARMUP {
            samples.push((now_ns() - start) / 2);
        }
    }
    client.send(&STOP.to_le_bytes())?;
    echo.join()
        .map_err(|_| anyhow::anyhow!("echo thread panicked"))??;
    Ok(samples)
}
