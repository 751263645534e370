//! A TUN device: a network interface whose packets are read from and written to a file
//! descriptor. Opened from a thread inside a namespace, the interface lives in that namespace,
//! while its descriptor can be used from any thread.

use std::fs::{File, OpenOptions};
use std::io::{self, Read as _, Write as _};
use std::os::fd::{AsFd, BorrowedFd};

use rustix::fs::OFlags;
use rustix::ioctl::{opcode, Opcode, Updater};

/// `TUNSETIFF`: `_IOW('T', 202, int)` (the argument is really a `struct ifreq`).
const TUNSETIFF: Opcode = opcode::write::<core::ffi::c_int>(b'T', 202);
/// An IP-level device (no Ethernet header).
const IFF_TUN: i16 = 0x0001;
/// No 4-byte packet-information prefix on each packet.
const IFF_NO_PI: i16 = 0x1000;
/// The kernel's interface name limit, with its terminating zero.
const IFNAMSIZ: usize = 16;

/// `struct ifreq` as TUNSETIFF reads it: the name, then the flags in the 24-byte union.
#[repr(C)]
struct IfReq {
    name: [u8; IFNAMSIZ],
    flags: i16,
    _pad: [u8; 22],
}

/// One TUN interface, open for reading and writing packets (non-blocking).
pub struct Tun {
    file: File,
    name: String,
}

impl Tun {
    /// Creates the interface `name` in the calling thread's network namespace.
    pub fn create(name: &str) -> io::Result<Self> {
        if name.is_empty() || name.len() >= IFNAMSIZ {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("interface name {name:?} must have 1 to 15 bytes"),
            ));
        }
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .open("/dev/net/tun")?;
        let mut request = IfReq {
            name: [0; IFNAMSIZ],
            flags: IFF_TUN | IFF_NO_PI,
            _pad: [0; 22],
        };
        request.name[..name.len()].copy_from_slice(name.as_bytes());
        // SAFETY: TUNSETIFF reads and writes back a `struct ifreq`, which `IfReq` lays out (name,
        // then a 24-byte union whose first member is the flags); the kernel writes no more than
        // its size.
        unsafe {
            let set = Updater::<TUNSETIFF, IfReq>::new(&mut request);
            rustix::ioctl::ioctl(&file, set)?;
        }
        let flags = rustix::fs::fcntl_getfl(&file)?;
        rustix::fs::fcntl_setfl(&file, flags | OFlags::NONBLOCK)?;
        Ok(Self {
            file,
            name: name.to_string(),
        })
    }

    /// The interface's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// One packet into `buf`, or `WouldBlock` when there is none.
    pub fn recv(&self, buf: &mut [u8]) -> io::Result<usize> {
        (&self.file).read(buf)
    }

    /// Hands one packet to the namespace's network stack.
    pub fn send(&self, packet: &[u8]) -> io::Result<usize> {
        (&self.file).write(packet)
    }
}

impl AsFd for Tun {
    fn as_fd(&self) -> BorrowedFd<'_> {
        self.file.as_fd()
    }
}
