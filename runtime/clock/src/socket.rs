//! A UDP socket whose receive times come from the kernel, expressed in `CLOCK_MONOTONIC`.
//!
//! `SO_TIMESTAMPNS` stamps each datagram when the network stack receives it, so the time a thread
//! takes to wake up and read it (tens of microseconds to milliseconds on a busy host) stays out of
//! the measurement. The kernel stamps in `CLOCK_REALTIME`, which can be stepped; we therefore use
//! the stamp only for the datagram's *age* (realtime now minus realtime stamp, microseconds) and
//! subtract that age from a monotonic reading taken at the same moment. A negative or implausibly
//! large age (a realtime step in between) falls back to the monotonic time of the read itself.
//!
//! `SO_TIMESTAMPING` also gives software *transmit* stamps, taken as the datagram enters the
//! device, read back from the error queue after the send. That is too late to go inside the
//! datagram, so the server cannot use it for t3, but the client keeps t1 to itself and does: the
//! send path of a thread that just woke from a long sleep is measurably slower than that of one
//! already running, which would otherwise show up as a one-way asymmetry.

use std::io::{self, IoSliceMut};
use std::net::{SocketAddr, UdpSocket};
use std::os::fd::AsRawFd;
use std::time::Duration;

use nix::sys::socket::{
    self, sockopt, ControlMessageOwned, MsgFlags, RecvMsg, SockaddrStorage, TimestampingFlag,
};
use nix::sys::time::TimeSpec;
use rustix::event::{PollFd, PollFlags, Timespec};
use rustix::io::Errno;
use rustix::time::ClockId;

use crate::local_clock::monotonic_ns;

/// An age above this means the realtime clock was stepped between the stamp and our read.
const MAX_PLAUSIBLE_AGE_NS: i64 = 1_000_000_000;

/// Room for the control messages one read can carry: `SCM_TIMESTAMPNS` (one timespec, 32 bytes
/// with its header), `SCM_TIMESTAMPING` (three, 64 bytes) on a socket that asked for transmit
/// stamps, and on the error queue the `IP_RECVERR`/`IPV6_RECVERR` error (up to 64 bytes). Control
/// data that does not fit is truncated, and then none of it is read. Aligned like the `cmsghdr`s
/// the kernel writes into it.
#[repr(C, align(8))]
struct ControlBuffer([u8; 256]);

impl ControlBuffer {
    fn new() -> Self {
        Self([0; 256])
    }
}

pub(crate) struct Received {
    pub len: usize,
    pub from: SocketAddr,
    /// `CLOCK_MONOTONIC` at the moment the kernel received the datagram.
    pub monotonic_ns: i64,
}

pub(crate) struct TimestampedSocket {
    socket: UdpSocket,
}

impl TimestampedSocket {
    /// Enables kernel receive stamps; where the kernel refuses, receive times are taken at the read.
    pub fn new(socket: UdpSocket) -> io::Result<Self> {
        socket.set_nonblocking(true)?;
        if let Err(errno) = socket::setsockopt(&socket, sockopt::ReceiveTimestampns, &true) {
            tracing::warn!(error = %io::Error::from(errno), "no kernel receive timestamps; using the time of the read");
        }
        Ok(Self { socket })
    }

    /// Asks for software transmit stamps, read back with [`Self::transmit_stamp`]; false when
    /// the kernel refuses.
    pub fn enable_transmit_stamps(&self) -> bool {
        let flags = TimestampingFlag::SOF_TIMESTAMPING_TX_SOFTWARE
            | TimestampingFlag::SOF_TIMESTAMPING_SOFTWARE
            | TimestampingFlag::SOF_TIMESTAMPING_OPT_TSONLY;
        socket::setsockopt(&self.socket, sockopt::Timestamping, &flags).is_ok()
    }

    /// Empties the error queue and returns the newest transmit stamp in it, in `CLOCK_MONOTONIC`.
    pub fn transmit_stamp(&self) -> Option<i64> {
        let mut newest = None;
        loop {
            let mut control = ControlBuffer::new();
            // There is no payload to read (OPT_TSONLY), nor an address.
            let Ok(message) = socket::recvmsg::<()>(
                self.socket.as_raw_fd(),
                &mut [],
                Some(&mut control.0),
                MsgFlags::MSG_ERRQUEUE | MsgFlags::MSG_DONTWAIT,
            ) else {
                return newest;
            };
            let read_monotonic = monotonic_ns();
            let read_realtime = realtime_ns();
            let stamp = control_stamp(&message, |control| match control {
                // The first of its three timespecs is the software stamp.
                ControlMessageOwned::ScmTimestampsns(stamps) => Some(stamps.system),
                _ => None,
            });
            if let Some(stamp) = stamp {
                newest = to_monotonic(stamp, read_monotonic, read_realtime);
            }
        }
    }

    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    pub fn send_to(&self, datagram: &[u8], to: SocketAddr) -> io::Result<usize> {
        self.socket.send_to(datagram, to)
    }

    /// Waits at most `timeout` for a datagram (or a transmit stamp); true when one waits.
    pub fn wait_readable(&self, timeout: Duration) -> io::Result<bool> {
        Ok(wait_readable_any(&[self], timeout)?[0])
    }

    /// Reads one datagram without blocking; `WouldBlock` when there is none.
    pub fn recv(&self, buf: &mut [u8]) -> io::Result<Received> {
        let mut control = ControlBuffer::new();
        let mut iov = [IoSliceMut::new(buf)];
        let result = socket::recvmsg::<SockaddrStorage>(
            self.socket.as_raw_fd(),
            &mut iov,
            Some(&mut control.0),
            MsgFlags::empty(),
        );
        let read_monotonic = monotonic_ns();
        let read_realtime = realtime_ns();
        let message = result.map_err(io::Error::from)?;
        let monotonic_ns = control_stamp(&message, |control| match control {
            ControlMessageOwned::ScmTimestampns(stamp) => Some(stamp),
            _ => None,
        })
        .and_then(|stamp| to_monotonic(stamp, read_monotonic, read_realtime))
        .unwrap_or(read_monotonic);
        let from = message
            .address
            .as_ref()
            .and_then(socket_addr)
            .ok_or_else(|| io::Error::other("datagram from a non-IP address"))?;
        Ok(Received {
            len: message.bytes,
            from,
            monotonic_ns,
        })
    }
}

/// Waits at most `timeout` until one of `sockets` has a datagram; which ones do.
pub(crate) fn wait_readable_any(
    sockets: &[&TimestampedSocket],
    timeout: Duration,
) -> io::Result<Vec<bool>> {
    let mut polls: Vec<PollFd<'_>> = sockets
        .iter()
        .map(|s| PollFd::new(&s.socket, PollFlags::IN))
        .collect();
    // A timeout too long for a timespec is as good as none.
    let timeout = Timespec::try_from(timeout).ok();
    let any = match rustix::event::poll(&mut polls, timeout.as_ref()) {
        Ok(count) => count > 0,
        Err(Errno::INTR) => false,
        Err(errno) => return Err(errno.into()),
    };
    Ok(polls
        .iter()
        .map(|p| any && p.revents().intersects(PollFlags::IN | PollFlags::ERR))
        .collect())
}

fn realtime_ns() -> i64 {
    let now = rustix::time::clock_gettime(ClockId::Realtime);
    now.tv_sec * 1_000_000_000 + now.tv_nsec
}

/// The realtime `stamp` as monotonic time, from the pair of clocks read just after it; `None`
/// when its age is implausible (the realtime clock was stepped in between).
fn to_monotonic(stamp: i64, read_monotonic: i64, read_realtime: i64) -> Option<i64> {
    let age = read_realtime - stamp;
    (0..MAX_PLAUSIBLE_AGE_NS)
        .contains(&age)
        .then_some(read_monotonic - age)
}

/// The first stamp `pick` finds in the control messages of `message`, in realtime nanoseconds.
/// Truncated control data (too small a buffer) gives none, as if the kernel had not stamped.
fn control_stamp<S>(
    message: &RecvMsg<'_, '_, S>,
    pick: impl Fn(ControlMessageOwned) -> Option<TimeSpec>,
) -> Option<i64> {
    let stamp = message.cmsgs().ok()?.find_map(pick)?;
    Some(stamp.tv_sec() * 1_000_000_000 + stamp.tv_nsec())
}

fn socket_addr(storage: &SockaddrStorage) -> Option<SocketAddr> {
    if let Some(v4) = storage.as_sockaddr_in() {
        return Some(SocketAddr::V4((*v4).into()));
    }
    storage
        .as_sockaddr_in6()
        .map(|v6| SocketAddr::V6((*v6).into()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_transmit_time_lies_within_the_send_call() {
        let sender =
            TimestampedSocket::new(UdpSocket::bind("127.0.0.1:0").expect("bind")).expect("socket");
        let receiver = UdpSocket::bind("127.0.0.1:0").expect("bind");
        assert!(sender.enable_transmit_stamps());
        let before = monotonic_ns();
        sender
            .send_to(b"ping", receiver.local_addr().expect("addr"))
            .expect("send");
        let after = monotonic_ns();
        let stamp = sender.transmit_stamp().expect("a transmit stamp");
        assert!(
            before <= stamp && stamp <= after,
            "{before} <= {stamp} <= {after}"
        );
        assert_eq!(sender.transmit_stamp(), None, "the error queue was emptied");
    }

    #[test]
    fn kernel_receive_time_lies_between_the_send_and_the_read() {
        let receiver =
            TimestampedSocket::new(UdpSocket::bind("127.0.0.1:0").expect("bind")).expect("socket");
        let sender = UdpSocket::bind("127.0.0.1:0").expect("bind");
        let before_send = monotonic_ns();
        sender
            .send_to(b"ping", receiver.local_addr().expect("addr"))
            .expect("send");
        assert!(receiver
            .wait_readable(Duration::from_secs(5))
            .expect("poll"));
        let mut buf = [0; 16];
        let received = receiver.recv(&mut buf).expect("recv");
        let after_read = monotonic_ns();
        assert_eq!(&buf[..received.len], b"ping");
        assert_eq!(received.from, sender.local_addr().expect("addr"));
        assert!(before_send <= received.monotonic_ns && received.monotonic_ns <= after_read);
    }
}
