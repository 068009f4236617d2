//! Remote mode, the paper's "visual chatting": the character is drawn from the
//! stream packets of `tracker track … --stream udp://HOST:PORT` alone.
//!
//! Malformed packets (bad length, magic, version, counts, CRC, floats), stale
//! ones (an older or repeated sequence number, i.e. reordered or duplicated) and
//! lost ones (gaps in the sequence) are counted and shown; none stops the viewer.

use std::net::UdpSocket;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use mimic_formats::Packet;
use mimic_tracker::model::imitation::FacePose;
use mimic_tracker::pipeline::{FrameResult, TrackerParams};

use crate::worker::Waker;

/// A sequence number further back than this is taken as the sender starting again.
pub const RESTART_GAP: u32 = 300;

/// What the receiver has seen.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RemoteStats {
    /// Datagrams received.
    pub received: u64,
    /// Packets used.
    pub accepted: u64,
    /// Rejected by the decoder.
    pub malformed: u64,
    /// Older than (or the same as) one already used: reordered or duplicated.
    pub stale: u64,
    /// Sequence numbers never seen (gaps).
    pub lost: u64,
    /// The sender started again (sequence jumped far back).
    pub restarts: u64,
    /// The decoder's last complaint.
    pub last_error: Option<String>,
    /// Size of the last accepted packet, bytes.
    pub last_bytes: usize,
    pub bytes_accepted: u64,
}

/// Decides per datagram: decode, then keep only packets newer than the last one.
#[derive(Debug, Default)]
pub struct PacketFilter {
    last: Option<u32>,
    pub stats: RemoteStats,
}

impl PacketFilter {
    pub fn accept(&mut self, bytes: &[u8]) -> Option<Packet> {
        self.stats.received += 1;
        let p = match Packet::decode(bytes, "packet") {
            Ok(p) => p,
            Err(e) => {
                self.stats.malformed += 1;
                self.stats.last_error = Some(e.to_string());
                return None;
            }
        };
        if let Some(last) = self.last {
            let ahead = p.sequence.wrapping_sub(last);
            let behind = last.wrapping_sub(p.sequence);
            if ahead == 0 || (ahead > u32::MAX / 2 && behind <= RESTART_GAP) {
                self.stats.stale += 1;
                return None;
            }
            if ahead > u32::MAX / 2 {
                self.stats.restarts += 1;
            } else {
                self.stats.lost += (ahead - 1) as u64;
            }
        }
        self.last = Some(p.sequence);
        self.stats.accepted += 1;
        self.stats.last_bytes = bytes.len();
        self.stats.bytes_accepted += bytes.len() as u64;
        Some(p)
    }
}

pub use mimic_tracker::convert::region_pose;

/// A `FrameResult` carrying what a packet says: success, e, pose, points.
pub fn packet_result(p: &Packet, params: &TrackerParams) -> FrameResult {
    let face = FacePose {
        centre: [p.pose[0] as f64, p.pose[1] as f64],
        scale: p.pose[2] as f64,
        roll: p.pose[3] as f64,
    };
    let pose = if p.pose_valid {
        region_pose(&face, params)
    } else {
        None
    };
    let success = p.success && pose.is_some() && !p.expression.is_empty();
    FrameResult {
        success,
        confidence: p.confidence,
        points: p
            .points
            .iter()
            .map(|q| [q[0] as f64, q[1] as f64])
            .collect(),
        point_confidence: p
            .point_confidence
            .iter()
            .map(|&c| c as f32 / 255.0)
            .collect(),
        e: (!p.expression.is_empty()).then(|| p.expression.iter().map(|&v| v as f64).collect()),
        pose: pose.unwrap_or_default(),
        ..FrameResult::default()
    }
}

/// The receiving thread.
pub struct Listener {
    packets: Receiver<Packet>,
    stats: Arc<Mutex<PacketFilter>>,
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<()>>,
    pub local_addr: std::net::SocketAddr,
}

impl Listener {
    /// Binds `HOST:PORT` (as from `--listen udp://HOST:PORT`).
    pub fn bind(addr: &str, waker: Option<Waker>) -> Result<Listener, String> {
        let socket = UdpSocket::bind(addr)
            .map_err(|e| format!("--listen udp://{addr}: cannot listen there: {e}"))?;
        socket
            .set_read_timeout(Some(Duration::from_millis(100)))
            .map_err(|e| format!("--listen udp://{addr}: {e}"))?;
        let local_addr = socket
            .local_addr()
            .map_err(|e| format!("--listen udp://{addr}: {e}"))?;
        let (tx, rx) = mpsc::channel();
        let filter = Arc::new(Mutex::new(PacketFilter::default()));
        let stop = Arc::new(AtomicBool::new(false));
        let (f2, s2) = (filter.clone(), stop.clone());
        let handle = std::thread::Builder::new()
            .name("mimic-listen".into())
            .spawn(move || {
                // Larger than any valid packet (48 + 9·4096 + 4·256), so an oversized one shows as malformed.
                let mut buf = vec![0u8; 65536];
                while !s2.load(Ordering::Relaxed) {
                    match socket.recv(&mut buf) {
                        Ok(n) => {
                            // Counted and queued under one lock, so that a reader's
                            // snapshot (`drain_with_stats`) never counts a packet it
                            // has not been handed.
                            let Ok(mut f) = f2.lock() else { return };
                            if let Some(p) = f.accept(&buf[..n]) {
                                if tx.send(p).is_err() {
                                    return;
                                }
                            }
                            drop(f);
                            if let Some(w) = &waker {
                                w();
                            }
                        }
                        Err(e)
                            if matches!(
                                e.kind(),
                                std::io::ErrorKind::WouldBlock
                                    | std::io::ErrorKind::TimedOut
                                    | std::io::ErrorKind::Interrupted
                            ) => {}
                        Err(_) => {
                            // e.g. ICMP errors surfacing on some systems: keep listening.
                            std::thread::sleep(Duration::from_millis(10));
                        }
                    }
                }
            })
            .map_err(|e| format!("cannot start the receiving thread: {e}"))?;
        Ok(Listener {
            packets: rx,
            stats: filter,
            stop,
            handle: Some(handle),
            local_addr,
        })
    }

    /// Every packet accepted since the last call, oldest first.
    pub fn drain(&self) -> Vec<Packet> {
        let mut out = Vec::new();
        while let Ok(p) = self.packets.try_recv() {
            out.push(p);
        }
        out
    }

    /// [`Listener::drain`] and the receiver's counts as one consistent snapshot: the
    /// counts describe exactly the packets returned so far.
    pub fn drain_with_stats(&self) -> (Vec<Packet>, RemoteStats) {
        match self.stats.lock() {
            Ok(f) => (self.drain(), f.stats.clone()),
            Err(_) => (self.drain(), RemoteStats::default()),
        }
    }
}

impl Drop for Listener {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}
