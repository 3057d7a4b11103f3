//! The DDS side: one RustDDS participant, ROS 2 topic names, QoS, and samples as raw CDR
//! bodies (decoded by [`crate::msgs`], so every malformed sample is counted here and not
//! lost inside the DDS stack).
//!
//! ROS 2's DDS middlewares put a topic `/ns/name` on the DDS topic `rt/ns/name` with the
//! type name of [`crate::msgs`] (the ROS 2 design article "Topic and Service name mapping
//! to DDS"); [`dds_topic`] builds those names.

use std::net::IpAddr;

use rustdds::no_key::{Decode, DefaultDecoder, DeserializerAdapter, SerializerAdapter};
use rustdds::{
    policy, DomainParticipant, DomainParticipantBuilder, QosPolicies, QosPolicyBuilder,
    RepresentationIdentifier, TopicKind,
};

use crate::cdr::{CdrError, Reader};

/// A sample as received: its encapsulation identifier and body.
#[derive(Debug, Clone)]
pub struct RawSample {
    /// The 2-byte representation identifier (`00 01`: CDR little-endian).
    pub encapsulation: [u8; 2],
    /// The body after the 4-byte encapsulation header.
    pub body: Vec<u8>,
}

impl RawSample {
    /// A CDR reader of the body, or the error of a non-CDR encapsulation.
    pub fn reader(&self) -> Result<Reader<'_>, CdrError> {
        Reader::for_encapsulation(&self.body, self.encapsulation)
    }
}

/// The RustDDS adapter that keeps the bytes (no decoding inside the DDS stack).
pub struct RawAdapter;

/// The raw adapter never fails.
#[derive(Debug)]
pub struct NoError;

impl std::fmt::Display for NoError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("no error")
    }
}

impl std::error::Error for NoError {}

// Every encapsulation is taken, so a sample in an encoding the bridge does not read reaches
// the bridge and is counted, instead of being dropped silently by the DDS stack.
const ENCODINGS: [RepresentationIdentifier; 6] = [
    RepresentationIdentifier::CDR_LE,
    RepresentationIdentifier::CDR_BE,
    RepresentationIdentifier::PL_CDR_LE,
    RepresentationIdentifier::PL_CDR_BE,
    RepresentationIdentifier::CDR2_LE,
    RepresentationIdentifier::CDR2_BE,
];

impl DeserializerAdapter<RawSample> for RawAdapter {
    type Error = NoError;
    type Decoded = RawSample;
    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        &ENCODINGS
    }
    fn transform_decoded(d: RawSample) -> RawSample {
        d
    }
}

/// The decoder of [`RawAdapter`].
#[derive(Clone)]
pub struct RawDecoder;

impl<'de> Decode<'de, RawSample> for RawDecoder {
    type Error = NoError;
    fn decode_bytes(
        self,
        input: &'de [u8],
        encoding: RepresentationIdentifier,
    ) -> Result<RawSample, NoError> {
        Ok(RawSample {
            encapsulation: encoding.to_bytes(),
            body: input.to_vec(),
        })
    }
}

impl DefaultDecoder<RawSample> for RawAdapter {
    type Decoder = RawDecoder;
    const DECODER: RawDecoder = RawDecoder;
}

/// An outgoing body, written as CDR little-endian.
#[derive(Debug, Clone)]
pub struct Body(pub Vec<u8>);

impl SerializerAdapter<Body> for RawAdapter {
    type Error = NoError;
    fn output_encoding() -> RepresentationIdentifier {
        RepresentationIdentifier::CDR_LE
    }
    fn to_bytes(v: &Body) -> Result<rustdds::bytes::Bytes, NoError> {
        Ok(rustdds::bytes::Bytes::from(v.0.clone()))
    }
}

/// Errors of the DDS side.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// A namespace that is not a ROS 2 name.
    #[error("--namespace {0:?}: {1}")]
    Namespace(String, &'static str),
    /// A domain id out of 0..=232 (the RTPS port formula's range).
    #[error("--domain {0}: must be within 0..=232")]
    Domain(u32),
    /// RustDDS refused to create an entity.
    #[error("DDS: {0}")]
    Dds(String),
}

/// The normalised namespace: `""` for none, else `/a/b` (a leading `/` added). Tokens must
/// be ROS 2 names: letters, digits and `_`, not starting with a digit, no empty token.
pub fn namespace(ns: &str) -> Result<String, NodeError> {
    let t = ns.trim_start_matches('/');
    if t.is_empty() {
        return Ok(String::new());
    }
    if ns.ends_with('/') {
        return Err(NodeError::Namespace(ns.into(), "must not end with '/'"));
    }
    for tok in t.split('/') {
        let ok = !tok.is_empty()
            && !tok.starts_with(|c: char| c.is_ascii_digit())
            && tok.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !ok {
            return Err(NodeError::Namespace(
                ns.into(),
                "each token must be letters, digits and '_', not starting with a digit",
            ));
        }
    }
    Ok(format!("/{t}"))
}

/// The DDS topic of ROS 2 topic `name` (relative) in namespace `ns` (normalised);
/// an absolute `name` (leading `/`, e.g. `/clock`) ignores the namespace.
pub fn dds_topic(ns: &str, name: &str) -> String {
    match name.strip_prefix('/') {
        Some(abs) => format!("rt/{abs}"),
        None => format!("rt{ns}/{name}"),
    }
}

/// Reliable, keep-last `depth`, volatile: what the bridges use on every topic (a reliable
/// writer is matched by both reliable and best-effort readers).
pub fn reliable(depth: i32) -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(policy::Reliability::Reliable {
            max_blocking_time: rustdds::Duration::from_millis(100),
        })
        .history(policy::History::KeepLast { depth })
        .durability(policy::Durability::Volatile)
        .build()
}

/// A writer of one topic.
pub struct Pub {
    w: rustdds::no_key::DataWriter<Body, RawAdapter>,
}

impl Pub {
    /// Publish one CDR body.
    pub fn publish(&self, body: Vec<u8>) -> Result<(), NodeError> {
        self.w
            .write(Body(body), None)
            .map_err(|e| NodeError::Dds(format!("write: {e:?}")))
    }
}

/// A reader of one topic.
pub struct Sub {
    r: rustdds::no_key::DataReader<RawSample, RawAdapter>,
}

impl Sub {
    /// The next sample, if one is waiting.
    pub fn take(&mut self) -> Option<RawSample> {
        match self.r.take_next_sample() {
            Ok(Some(s)) => Some(s.into_value()),
            _ => None,
        }
    }
}

/// One participant with its publisher and subscriber.
pub struct Node {
    dp: DomainParticipant,
    publisher: rustdds::Publisher,
    subscriber: rustdds::Subscriber,
    ns: String,
}

impl Node {
    /// Join `domain` with the namespace `ns`; with `only` set, use only those local
    /// addresses (e.g. 127.0.0.1 for loopback).
    pub fn new(domain: u32, ns: &str, only: &[IpAddr]) -> Result<Node, NodeError> {
        if domain > 232 {
            return Err(NodeError::Domain(domain));
        }
        let ns = namespace(ns)?;
        let mut b = DomainParticipantBuilder::new(domain as u16);
        if !only.is_empty() {
            b = b.with_only_networks(only.iter().copied());
        }
        let dp = b
            .build()
            .map_err(|e| NodeError::Dds(format!("participant: {e:?}")))?;
        let q = reliable(10);
        let publisher = dp
            .create_publisher(&q)
            .map_err(|e| NodeError::Dds(format!("publisher: {e:?}")))?;
        let subscriber = dp
            .create_subscriber(&q)
            .map_err(|e| NodeError::Dds(format!("subscriber: {e:?}")))?;
        Ok(Node {
            dp,
            publisher,
            subscriber,
            ns,
        })
    }

    /// The normalised namespace.
    pub fn namespace(&self) -> &str {
        &self.ns
    }

    fn topic(
        &self,
        name: &str,
        type_name: &str,
        q: &QosPolicies,
    ) -> Result<rustdds::Topic, NodeError> {
        self.dp
            .create_topic(
                dds_topic(&self.ns, name),
                type_name.into(),
                q,
                TopicKind::NoKey,
            )
            .map_err(|e| NodeError::Dds(format!("topic {name}: {e:?}")))
    }

    /// A writer of ROS 2 topic `name` of DDS type `type_name`.
    pub fn publisher(&self, name: &str, type_name: &str, q: QosPolicies) -> Result<Pub, NodeError> {
        let t = self.topic(name, type_name, &q)?;
        let w = self
            .publisher
            .create_datawriter_no_key::<Body, RawAdapter>(&t, Some(q))
            .map_err(|e| NodeError::Dds(format!("writer {name}: {e:?}")))?;
        Ok(Pub { w })
    }

    /// A reader of ROS 2 topic `name` of DDS type `type_name`.
    pub fn subscription(
        &self,
        name: &str,
        type_name: &str,
        q: QosPolicies,
    ) -> Result<Sub, NodeError> {
        let t = self.topic(name, type_name, &q)?;
        let r = self
            .subscriber
            .create_datareader_no_key::<RawSample, RawAdapter>(&t, Some(q))
            .map_err(|e| NodeError::Dds(format!("reader {name}: {e:?}")))?;
        Ok(Sub { r })
    }
}

/// What a bridge received and dropped.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counts {
    /// Samples received on the bridge's subscriptions.
    pub received: u64,
    /// Samples that did not decode as their topic's type (dropped).
    pub malformed: u64,
    /// Samples that decoded but were refused: a wrong array length, a non-finite or
    /// implausible value, a quaternion that is not a unit one (dropped).
    pub rejected: u64,
    /// Samples for another time than the one waited for (dropped).
    pub stale: u64,
}

impl std::fmt::Display for Counts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "received {}, malformed {}, rejected {}, stale {}",
            self.received, self.malformed, self.rejected, self.stale
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names() {
        assert_eq!(namespace("").unwrap(), "");
        assert_eq!(namespace("/").unwrap(), "");
        assert_eq!(namespace("auv1").unwrap(), "/auv1");
        assert_eq!(namespace("/fleet/auv_2").unwrap(), "/fleet/auv_2");
        assert!(namespace("/a/").is_err());
        assert!(namespace("/a//b").is_err());
        assert!(namespace("/1a").is_err());
        assert!(namespace("/a-b").is_err());
        assert_eq!(dds_topic("/auv1", "odom"), "rt/auv1/odom");
        assert_eq!(dds_topic("", "odom"), "rt/odom");
        assert_eq!(dds_topic("/auv1", "/clock"), "rt/clock");
    }
}
