//! A MAVLink 2 link over UDP: the endpoint syntax (`udpin:HOST:PORT`, `udpout:HOST:PORT`),
//! a frame decoder that checks every frame (start byte, length, incompatibility flags,
//! message id, CRC with the dialect's CRC_EXTRA, payload, sequence) and counts what it
//! drops, and sending several messages in one datagram.
//!
//! The decoder is our own (the `mavlink` crate's reader skips bad frames without saying
//! so): it follows the MAVLink 2 serialisation (mavlink.io, "Packet Serialization") and uses
//! the crate for the CRC, the CRC_EXTRA table and the payload parsers.

use std::collections::HashMap;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::time::{Duration, Instant};

use mavlink::dialects::common::MavMessage;
use mavlink::{MavHeader, MavlinkVersion, Message};

/// Errors of the link.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// The endpoint text is not `udpin:HOST:PORT` or `udpout:HOST:PORT`.
    #[error("--mavlink {0:?}: expected udpin:HOST:PORT or udpout:HOST:PORT")]
    Endpoint(String),
    /// The host:port does not resolve.
    #[error("--mavlink {0:?}: cannot resolve the address: {1}")]
    Resolve(String, String),
    /// A socket call failed.
    #[error("MAVLink socket: {0}")]
    Io(#[from] std::io::Error),
}

/// Where the link goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Endpoint {
    /// Listen on this address; the peer is whoever sends (the source of the latest datagram
    /// with a valid frame).
    In(SocketAddr),
    /// Send to this address from an ephemeral port on the same loopback or host.
    Out(SocketAddr),
}

impl Endpoint {
    /// Parse `udpin:HOST:PORT` or `udpout:HOST:PORT`.
    pub fn parse(text: &str) -> Result<Endpoint, LinkError> {
        let (mode, rest) = text
            .split_once(':')
            .ok_or_else(|| LinkError::Endpoint(text.to_string()))?;
        if rest.is_empty() || !rest.contains(':') {
            return Err(LinkError::Endpoint(text.to_string()));
        }
        let addr = rest
            .to_socket_addrs()
            .map_err(|e| LinkError::Resolve(text.to_string(), e.to_string()))?
            .next()
            .ok_or_else(|| LinkError::Resolve(text.to_string(), "no address".to_string()))?;
        match mode {
            "udpin" => Ok(Endpoint::In(addr)),
            "udpout" => Ok(Endpoint::Out(addr)),
            _ => Err(LinkError::Endpoint(text.to_string())),
        }
    }
}

/// What the link received and dropped. Every count is of frames unless it says bytes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counts {
    /// Datagrams received.
    pub datagrams: u64,
    /// Frames that passed every check and were handed on.
    pub frames: u64,
    /// Bytes outside any frame (no start byte where a frame should begin), skipped.
    pub junk_bytes: u64,
    /// Frames cut short by the end of their datagram.
    pub truncated: u64,
    /// Frames whose CRC did not match (the decoder resynchronises on the next start byte).
    pub bad_crc: u64,
    /// Frames with a message id the common dialect does not have.
    pub unknown_id: u64,
    /// Frames whose payload did not parse (e.g. an enum value out of range).
    pub parse_errors: u64,
    /// MAVLink 1 frames, and MAVLink 2 frames with incompatibility flags we do not support
    /// (anything but signing, whose signature is skipped, not checked).
    pub unsupported: u64,
    /// Frames whose sequence number was a repeat or behind the last one from the same
    /// system and component: dropped.
    pub out_of_order: u64,
    /// Frames missing in the sequence (gaps), counted not dropped.
    pub sequence_gaps: u64,
    /// Valid messages of a type the bridge does not use (heartbeats excepted).
    pub unexpected: u64,
    /// Valid messages with a time stamp the bridge is not waiting for (old or repeated).
    pub stale: u64,
    /// Valid messages with non-finite or implausible contents, or a frame or mode the
    /// bridge does not take.
    pub rejected: u64,
}

impl Counts {
    /// Frames and bytes dropped in all (not `sequence_gaps`, not `frames`).
    pub fn dropped(&self) -> u64 {
        self.truncated
            + self.bad_crc
            + self.unknown_id
            + self.parse_errors
            + self.unsupported
            + self.out_of_order
            + self.unexpected
            + self.stale
            + self.rejected
    }
}

impl std::fmt::Display for Counts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "datagrams={} frames={} junk_bytes={} truncated={} bad_crc={} unknown_id={} \
             parse_errors={} unsupported={} out_of_order={} sequence_gaps={} unexpected={} \
             stale={} rejected={}",
            self.datagrams,
            self.frames,
            self.junk_bytes,
            self.truncated,
            self.bad_crc,
            self.unknown_id,
            self.parse_errors,
            self.unsupported,
            self.out_of_order,
            self.sequence_gaps,
            self.unexpected,
            self.stale,
            self.rejected
        )
    }
}

const STX_V1: u8 = 0xFE;
const STX_V2: u8 = 0xFD;
const HEADER_V2: usize = 10;
const SIGNATURE: usize = 13;
const IFLAG_SIGNED: u8 = 0x01;

/// Per (system, component): the last sequence number accepted.
#[derive(Debug, Clone, Default)]
pub struct Decoder {
    last_seq: HashMap<(u8, u8), u8>,
}

impl Decoder {
    /// A decoder that has seen nothing.
    pub fn new() -> Self {
        Decoder::default()
    }

    /// Decode every frame of one datagram, counting what is dropped, into `out`.
    pub fn decode(
        &mut self,
        data: &[u8],
        counts: &mut Counts,
        out: &mut Vec<(MavHeader, MavMessage)>,
    ) {
        let mut i = 0;
        while i < data.len() {
            match data[i] {
                STX_V2 => {}
                STX_V1 => {
                    // A MAVLink 1 frame: skip it whole if its length says where it ends.
                    counts.unsupported += 1;
                    let len = data.get(i + 1).map_or(0, |&l| l as usize);
                    i = (i + 8 + len).min(data.len()).max(i + 1);
                    continue;
                }
                _ => {
                    counts.junk_bytes += 1;
                    i += 1;
                    continue;
                }
            }
            let rest = &data[i..];
            if rest.len() < HEADER_V2 + 2 {
                counts.truncated += 1;
                return;
            }
            let len = rest[1] as usize;
            let iflags = rest[2];
            if iflags & !IFLAG_SIGNED != 0 {
                counts.unsupported += 1;
                i += 1;
                continue;
            }
            let frame_len = HEADER_V2
                + len
                + 2
                + if iflags & IFLAG_SIGNED != 0 {
                    SIGNATURE
                } else {
                    0
                };
            if rest.len() < frame_len {
                counts.truncated += 1;
                return;
            }
            let seq = rest[4];
            let sys = rest[5];
            let comp = rest[6];
            let id = u32::from_le_bytes([rest[7], rest[8], rest[9], 0]);
            if MavMessage::default_message_from_id(id).is_none() {
                counts.unknown_id += 1;
                i += frame_len;
                continue;
            }
            let crc_end = HEADER_V2 + len;
            let crc = u16::from_le_bytes([rest[crc_end], rest[crc_end + 1]]);
            if mavlink::calculate_crc(&rest[1..crc_end], MavMessage::extra_crc(id)) != crc {
                counts.bad_crc += 1;
                i += 1;
                continue;
            }
            let payload = &rest[HEADER_V2..crc_end];
            let msg = match MavMessage::parse(MavlinkVersion::V2, id, payload) {
                Ok(m) => m,
                Err(_) => {
                    counts.parse_errors += 1;
                    i += frame_len;
                    continue;
                }
            };
            i += frame_len;
            if let Some(&last) = self.last_seq.get(&(sys, comp)) {
                let delta = seq.wrapping_sub(last);
                if delta == 0 || delta >= 128 {
                    counts.out_of_order += 1;
                    continue;
                }
                counts.sequence_gaps += u64::from(delta - 1);
            }
            self.last_seq.insert((sys, comp), seq);
            counts.frames += 1;
            out.push((
                MavHeader {
                    system_id: u32::from(sys),
                    component_id: comp,
                    sequence: seq,
                },
                msg,
            ));
        }
    }
}

/// Encode `msg` as a MAVLink 2 frame (unsigned) onto `out`.
pub fn encode(out: &mut Vec<u8>, header: MavHeader, msg: &MavMessage) {
    // Writing into a Vec does not fail.
    let _ = mavlink::write_v2_msg(out, header, msg);
}

/// A MAVLink 2 link over one UDP socket.
#[derive(Debug)]
pub struct Link {
    sock: UdpSocket,
    peer: Option<SocketAddr>,
    listening: bool,
    system_id: u8,
    component_id: u8,
    seq: u8,
    decoder: Decoder,
    /// What was received and dropped so far.
    pub counts: Counts,
    buf: Vec<u8>,
    tx: Vec<u8>,
}

impl Link {
    /// Open the link: bind the listening address (`udpin`) or an ephemeral port of the
    /// same family (`udpout`, 127.0.0.1 for a loopback peer). We send as `system_id`,
    /// `component_id`.
    pub fn open(ep: Endpoint, system_id: u8, component_id: u8) -> Result<Link, LinkError> {
        let (sock, peer, listening) = match ep {
            Endpoint::In(addr) => (UdpSocket::bind(addr)?, None, true),
            Endpoint::Out(addr) => {
                let local: SocketAddr = match addr {
                    SocketAddr::V4(a) if a.ip().is_loopback() => "127.0.0.1:0".parse(),
                    SocketAddr::V4(_) => "0.0.0.0:0".parse(),
                    SocketAddr::V6(_) => "[::]:0".parse(),
                }
                .map_err(|_| LinkError::Endpoint(addr.to_string()))?;
                (UdpSocket::bind(local)?, Some(addr), false)
            }
        };
        Ok(Link {
            sock,
            peer,
            listening,
            system_id,
            component_id,
            seq: 0,
            decoder: Decoder::new(),
            counts: Counts::default(),
            buf: vec![0; 65536],
            tx: Vec::with_capacity(1024),
        })
    }

    /// The local address of the socket.
    pub fn local_addr(&self) -> Result<SocketAddr, LinkError> {
        Ok(self.sock.local_addr()?)
    }

    /// The peer's address, once known.
    pub fn peer(&self) -> Option<SocketAddr> {
        self.peer
    }

    /// Send `msgs` in one datagram (nothing before a listening link has heard its peer).
    pub fn send(&mut self, msgs: &[MavMessage]) -> Result<(), LinkError> {
        let Some(peer) = self.peer else {
            return Ok(());
        };
        self.tx.clear();
        for m in msgs {
            let h = MavHeader {
                system_id: u32::from(self.system_id),
                component_id: self.component_id,
                sequence: self.seq,
            };
            self.seq = self.seq.wrapping_add(1);
            encode(&mut self.tx, h, m);
        }
        match self.sock.send_to(&self.tx, peer) {
            Ok(_) => Ok(()),
            // A peer that has gone away (ICMP port unreachable on loopback) is a link
            // loss, not an error: the bridges' time-outs deal with it.
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => Ok(()),
            Err(e) => Err(e.into()),
        }
    }

    /// Wait until a datagram arrives or `deadline` passes; decode it into `out` (cleared
    /// first). Returns `false` at the deadline. A datagram with no valid frame returns
    /// `true` with `out` empty.
    pub fn recv(
        &mut self,
        deadline: Instant,
        out: &mut Vec<(MavHeader, MavMessage)>,
    ) -> Result<bool, LinkError> {
        out.clear();
        loop {
            let now = Instant::now();
            if now >= deadline {
                return Ok(false);
            }
            let wait = (deadline - now).max(Duration::from_micros(100));
            self.sock.set_read_timeout(Some(wait))?;
            match self.sock.recv_from(&mut self.buf) {
                Ok((n, from)) => {
                    self.counts.datagrams += 1;
                    let data = &self.buf[..n];
                    self.decoder.decode(data, &mut self.counts, out);
                    if self.listening && !out.is_empty() {
                        self.peer = Some(from);
                    }
                    return Ok(true);
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock
                            | std::io::ErrorKind::TimedOut
                            | std::io::ErrorKind::Interrupted
                            | std::io::ErrorKind::ConnectionRefused
                            | std::io::ErrorKind::ConnectionReset
                    ) =>
                {
                    continue
                }
                Err(e) => return Err(e.into()),
            }
        }
    }
}

/// The messages we build, in one place: the header fields they share.
pub(crate) fn heartbeat(status: mavlink::dialects::common::MavState) -> MavMessage {
    use mavlink::dialects::common::*;
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_SUBMARINE,
        autopilot: MavAutopilot::MAV_AUTOPILOT_GENERIC,
        base_mode: MavModeFlag::MAV_MODE_FLAG_HIL_ENABLED,
        system_status: status,
        mavlink_version: 3,
    })
}
