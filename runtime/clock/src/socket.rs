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

use std::io;
use std::mem::{size_of, zeroed};
use std::net::{Ipv4Addr, Ipv6Addr, SocketAddr, SocketAddrV4, SocketAddrV6, UdpSocket};
use std::os::fd::AsRawFd;
use std::time::Duration;

use crate::local_clock::monotonic_ns;

/// `SO_TIMESTAMPNS` (`SO_TIMESTAMPNS_OLD`, a 64-bit timespec on 64-bit Linux); `SCM_` has the same value.
const SO_TIMESTAMPNS: libc::c_int = 35;
/// `SO_TIMESTAMPING` (`SO_TIMESTAMPING_OLD`); its control message carries three timespecs, the
/// first the software stamp.
const SO_TIMESTAMPING: libc::c_int = 37;
/// An age above this means the realtime clock was stepped between the stamp and our read.
const MAX_PLAUSIBLE_AGE_NS: i64 = 1_000_000_000;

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
        let enable: libc::c_int = 1;
        // SAFETY: a valid socket fd and a c_int option value of the size passed.
        let rc = unsafe {
            libc::setsockopt(
                socket.as_raw_fd(),
                libc::SOL_SOCKET,
                SO_TIMESTAMPNS,
                (&enable as *const libc::c_int).cast(),
                size_of::<libc::c_int>() as libc::socklen_t,
            )
        };
        if rc != 0 {
            tracing::warn!(error = %io::Error::last_os_error(), "no kernel receive timestamps; using the time of the read");
        }
        Ok(Self { socket })
    }

    /// Asks for software transmit stamps, read back with [`Self::transmit_stamp`]; false when
    /// the kernel refuses.
    pub fn enable_transmit_stamps(&self) -> bool {
        let flags = libc::SOF_TIMESTAMPING_TX_SOFTWARE
            | libc::SOF_TIMESTAMPING_SOFTWARE
            | libc::SOF_TIMESTAMPING_OPT_TSONLY;
        // SAFETY: a valid socket fd and a c_uint option value of the size passed.
        let rc = unsafe {
            libc::setsockopt(
                self.socket.as_raw_fd(),
                libc::SOL_SOCKET,
                SO_TIMESTAMPING,
                (&flags as *const libc::c_uint).cast(),
                size_of::<libc::c_uint>() as libc::socklen_t,
            )
        };
        rc == 0
    }

    /// Empties the error queue and returns the newest transmit stamp in it, in `CLOCK_MONOTONIC`.
    pub fn transmit_stamp(&self) -> Option<i64> {
        let mut newest = None;
        loop {
            let mut control = [0u64; 16];
            // SAFETY: all-zero is a valid msghdr; the control buffer outlives the call.
            let mut header: libc::msghdr = unsafe { zeroed() };
            header.msg_control = control.as_mut_ptr().cast();
            header.msg_controllen = size_of::<[u64; 16]>();
            // SAFETY: `header` points at live buffers; there is no payload (OPT_TSONLY).
            let rc = unsafe {
                libc::recvmsg(
                    self.socket.as_raw_fd(),
                    &mut header,
                    libc::MSG_ERRQUEUE | libc::MSG_DONTWAIT,
                )
            };
            if rc < 0 {
                return newest;
            }
            let read_monotonic = monotonic_ns();
            let read_realtime = realtime_ns();
            if let Some(stamp) = control_stamp(&header, SO_TIMESTAMPING) {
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
        // SAFETY: all-zero is a valid value for these plain C structs.
        let mut from: libc::sockaddr_storage = unsafe { zeroed() };
        let mut control = [0u64; 16];
        let mut iov = libc::iovec {
            iov_base: buf.as_mut_ptr().cast(),
            iov_len: buf.len(),
        };
        // SAFETY: as above.
        let mut header: libc::msghdr = unsafe { zeroed() };
        header.msg_name = (&mut from as *mut libc::sockaddr_storage).cast();
        header.msg_namelen = size_of::<libc::sockaddr_storage>() as libc::socklen_t;
        header.msg_iov = &mut iov;
        header.msg_iovlen = 1;
        header.msg_control = control.as_mut_ptr().cast();
        header.msg_controllen = size_of::<[u64; 16]>();
        // SAFETY: every pointer in `header` points at live buffers of the lengths given.
        let len = unsafe { libc::recvmsg(self.socket.as_raw_fd(), &mut header, 0) };
        let read_monotonic = monotonic_ns();
        let read_realtime = realtime_ns();
        if len < 0 {
            return Err(io::Error::last_os_error());
        }
        let monotonic_ns = control_stamp(&header, SO_TIMESTAMPNS)
            .and_then(|stamp| to_monotonic(stamp, read_monotonic, read_realtime))
            .unwrap_or(read_monotonic);
        let from =
            socket_addr(&from).ok_or_else(|| io::Error::other("datagram from a non-IP address"))?;
        Ok(Received {
            len: len as usize,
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
    let mut polls: Vec<libc::pollfd> = sockets
        .iter()
        .map(|s| libc::pollfd {
            fd: s.socket.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        })
        .collect();
    let timeout = libc::timespec {
        tv_sec: timeout.as_secs() as libc::time_t,
        tv_nsec: timeout.subsec_nanos() as libc::c_long,
    };
    // SAFETY: `polls` holds `polls.len()` valid pollfds, the timespec is valid, no signal mask.
    let rc = unsafe {
        libc::ppoll(
            polls.as_mut_ptr(),
            polls.len() as libc::nfds_t,
            &timeout,
            std::ptr::null(),
        )
    };
    if rc < 0 {
        let error = io::Error::last_os_error();
        if error.kind() != io::ErrorKind::Interrupted {
            return Err(error);
        }
    }
    Ok(polls
        .iter()
        .map(|p| rc > 0 && p.revents & (libc::POLLIN | libc::POLLERR) != 0)
        .collect())
}

fn realtime_ns() -> i64 {
    let mut now = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid, writable timespec; CLOCK_REALTIME always exists.
    unsafe { libc::clock_gettime(libc::CLOCK_REALTIME, &mut now) };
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

/// The first timespec of the `SOL_SOCKET` control message of type `kind`, in realtime nanoseconds.
fn control_stamp(header: &libc::msghdr, kind: libc::c_int) -> Option<i64> {
    // SAFETY: `header` was filled by recvmsg, so the CMSG macros walk initialised control data
    // within `msg_controllen`.
    unsafe {
        let mut message = libc::CMSG_FIRSTHDR(header);
        while !message.is_null() {
            if (*message).cmsg_level == libc::SOL_SOCKET && (*message).cmsg_type == kind {
                let stamp: libc::timespec =
                    std::ptr::read_unaligned(libc::CMSG_DATA(message).cast());
                return Some(stamp.tv_sec * 1_000_000_000 + stamp.tv_nsec);
            }
            message = libc::CMSG_NXTHDR(header, message);
        }
    }
    None
}

fn socket_addr(storage: &libc::sockaddr_storage) -> Option<SocketAddr> {
    match storage.ss_family as libc::c_int {
        libc::AF_INET => {
            // SAFETY: the family says the storage holds a sockaddr_in, which it is large enough for.
            let v4: libc::sockaddr_in =
                unsafe { std::ptr::read((storage as *const libc::sockaddr_storage).cast()) };
            let ip = Ipv4Addr::from(u32::from_be(v4.sin_addr.s_addr));
            Some(SocketAddr::V4(SocketAddrV4::new(
                ip,
                u16::from_be(v4.sin_port),
            )))
        }
        libc::AF_INET6 => {
            // SAFETY: as above, for sockaddr_in6.
            let v6: libc::sockaddr_in6 =
                unsafe { std::ptr::read((storage as *const libc::sockaddr_storage).cast()) };
            let ip = Ipv6Addr::from(v6.sin6_addr.s6_addr);
            Some(SocketAddr::V6(SocketAddrV6::new(
                ip,
                u16::from_be(v6.sin6_port),
                v6.sin6_flowinfo,
                v6.sin6_scope_id,
            )))
        }
        _ => None,
    }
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
