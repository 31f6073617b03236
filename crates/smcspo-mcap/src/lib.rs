//! ROS 2 messages recorded as rosbag2 writes MCAP, so that Foxglove, PlotJuggler, `ros2 bag`
//! and the Python readers open the file: profile `ros2`; one schema per message type
//! (`pkg/msg/Type`, encoding `ros2msg`, the type's full `.msg` text with its nested types,
//! [`definitions`]); channels with message encoding `cdr` and the publishers' offered QoS
//! (`offered_qos_profiles`, rosbag2's key); each message's payload the CDR bytes as our nodes
//! put them on the wire (the encapsulation header `00 01 00 00` of CDR little-endian, then the
//! body), its log time when it was received (or, offline, its stamp) and its publish time the
//! header's stamp when it has one (ns).
//!
//! [`PairChannels`] creates the channels of the smcspo pair's topics, for both writers of its
//! recordings (the DDS monitor and the offline tool).
//!
//! ```no_run
//! # use smcspo_mcap::*;
//! # use ros2_infra::msgs::JointState;
//! # fn demo(msg: &JointState) -> Result<(), McapError> {
//! let mut rec = FileRecorder::create("run.mcap".as_ref())?;
//! let mut js = rec.channel::<JointState>("/joint_states", &Offered::RELIABLE)?;
//! rec.write(&mut js, msg, 1_700_000_000_000_000_000)?;
//! let summary = rec.finish()?;
//! # Ok(()) }
//! ```

pub mod definitions;
pub mod pair;

pub use pair::PairChannels;

/// The MCAP crate this one writes with (its reader, for tests and tools).
pub use mcap;

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::marker::PhantomData;
use std::path::{Path, PathBuf};

use ros2_client::dds::rustdds::{serialization::to_writer_with_rep_id, RepresentationIdentifier};
use ros2_infra::msgs::{Clock, Float64MultiArray, JointState, RosMsg, Time, WrenchStamped};
use serde::Serialize;

/// A message type that can be recorded: its ROS name, CDR form and, if it has a header, the
/// stamp that becomes the record's publish time.
pub trait Recordable: RosMsg + Serialize {
    /// `header.stamp`, if the type has a header.
    fn stamp(&self) -> Option<Time>;
}

impl Recordable for JointState {
    fn stamp(&self) -> Option<Time> {
        Some(self.header.stamp)
    }
}

impl Recordable for WrenchStamped {
    fn stamp(&self) -> Option<Time> {
        Some(self.header.stamp)
    }
}

impl Recordable for Float64MultiArray {
    fn stamp(&self) -> Option<Time> {
        None
    }
}

/// `rosgraph_msgs/Clock` has no header: its publish time is its log time, as rosbag2 writes.
impl Recordable for Clock {
    fn stamp(&self) -> Option<Time> {
        None
    }
}

/// A ROS time as MCAP's unsigned nanoseconds (a time before the epoch as 0).
pub fn time_ns(t: Time) -> u64 {
    t.to_nanos().max(0) as u64
}

/// Error of a recording; names the file.
#[derive(Debug, thiserror::Error)]
pub enum McapError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: MCAP: {source}", path.display())]
    Mcap {
        path: PathBuf,
        #[source]
        source: mcap::McapError,
    },
    #[error("{}: no message definition for {ty} (topic {topic})", path.display())]
    UnknownType {
        path: PathBuf,
        ty: String,
        topic: String,
    },
    #[error("{}: topic {topic}: CDR encoding failed: {reason}", path.display())]
    Encode {
        path: PathBuf,
        topic: String,
        reason: String,
    },
}

/// The QoS a topic's publisher offers, recorded as rosbag2 does (`offered_qos_profiles`) so
/// that `ros2 bag play` republishes alike.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Offered {
    pub reliable: bool,
    pub transient_local: bool,
    pub depth: usize,
}

impl Offered {
    /// Reliable, volatile, keep-last 10: the pair's ordinary publishers
    /// (`ros2_infra::qos::PUBLISHER`).
    pub const RELIABLE: Offered = Offered {
        reliable: true,
        transient_local: false,
        depth: 10,
    };
    /// Reliable, volatile, keep-last 1: the simulator's `/clock`.
    pub const CLOCK: Offered = Offered {
        reliable: true,
        transient_local: false,
        depth: 1,
    };

    /// rosbag2 Jazzy's YAML form (a list of one profile; durations "infinite" as rmw's).
    pub fn yaml(&self) -> String {
        const INF: &str = "\n    sec: 9223372036\n    nsec: 854775807";
        format!(
            "- history: keep_last\n  depth: {}\n  reliability: {}\n  durability: {}\n  \
             deadline:{INF}\n  lifespan:{INF}\n  liveliness: automatic\n  \
             liveliness_lease_duration:{INF}\n  avoid_ros_namespace_conventions: false",
            self.depth,
            if self.reliable {
                "reliable"
            } else {
                "best_effort"
            },
            if self.transient_local {
                "transient_local"
            } else {
                "volatile"
            },
        )
    }
}

/// A topic of a recording, for messages of type `M`.
#[derive(Debug)]
pub struct Channel<M> {
    id: u16,
    topic: String,
    sequence: u32,
    count: u64,
    _type: PhantomData<fn(&M)>,
}

impl<M> Channel<M> {
    /// The topic's name.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// Messages written to it.
    pub fn count(&self) -> u64 {
        self.count
    }
}

/// A recording in progress. Messages may come in any order of time (a reader sorts by log
/// time through the file's indexes).
pub struct Recorder<W: Write + Seek> {
    writer: mcap::Writer<W>,
    /// Schema id per ROS type (`pkg/msg/Type`).
    schemas: BTreeMap<String, u16>,
    /// The payload being encoded, reused: writing a message allocates nothing once it has
    /// grown to the largest message.
    buf: Vec<u8>,
    /// For errors: the file, or what the writer is.
    path: PathBuf,
}

/// A recording into a file (buffered).
pub type FileRecorder = Recorder<BufWriter<File>>;

impl FileRecorder {
    /// Create (or truncate) `path` and start a recording in it.
    pub fn create(path: &Path) -> Result<FileRecorder, McapError> {
        let file = File::create(path).map_err(|source| McapError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Recorder::new(BufWriter::with_capacity(1 << 16, file), path)
    }

    /// Write the summary and footer and flush the file; returns the summary (counts per
    /// channel, time bounds).
    pub fn finish(self) -> Result<mcap::Summary, McapError> {
        let path = self.path.clone();
        let (summary, w) = self.finish_into()?;
        w.into_inner().map_err(|e| McapError::Io {
            path,
            source: e.into_error(),
        })?;
        Ok(summary)
    }
}

impl<W: Write + Seek> Recorder<W> {
    /// Start a recording into `w`; `path` names it in errors.
    pub fn new(w: W, path: &Path) -> Result<Recorder<W>, McapError> {
        let writer = mcap::WriteOptions::new()
            .profile("ros2")
            .compression(None)
            .library(concat!(
                "smcspo-mcap ",
                env!("CARGO_PKG_VERSION"),
                " (mcap-rs)"
            ))
            .create(w)
            .map_err(|source| McapError::Mcap {
                path: path.to_path_buf(),
                source,
            })?;
        Ok(Recorder {
            writer,
            schemas: BTreeMap::new(),
            buf: Vec::with_capacity(1024),
            path: path.to_path_buf(),
        })
    }

    fn mcap_err(&self, source: mcap::McapError) -> McapError {
        McapError::Mcap {
            path: self.path.clone(),
            source,
        }
    }

    /// A channel for `topic` with messages of type `M` (its schema added on first use).
    pub fn channel<M: Recordable>(
        &mut self,
        topic: &str,
        offered: &Offered,
    ) -> Result<Channel<M>, McapError> {
        let ty = M::ros_type();
        let schema = match self.schemas.get(&ty) {
            Some(id) => *id,
            None => {
                let text = definitions::full_text(&ty).ok_or_else(|| McapError::UnknownType {
                    path: self.path.clone(),
                    ty: ty.clone(),
                    topic: topic.to_string(),
                })?;
                let id = self
                    .writer
                    .add_schema(&ty, "ros2msg", text.as_bytes())
                    .map_err(|e| self.mcap_err(e))?;
                self.schemas.insert(ty, id);
                id
            }
        };
        let mut meta = BTreeMap::new();
        meta.insert("offered_qos_profiles".to_string(), offered.yaml());
        let id = self
            .writer
            .add_channel(schema, topic, "cdr", &meta)
            .map_err(|e| self.mcap_err(e))?;
        Ok(Channel {
            id,
            topic: topic.to_string(),
            sequence: 0,
            count: 0,
            _type: PhantomData,
        })
    }

    /// Record `msg` on `channel`, received at `log_time_ns`; its publish time is its header's
    /// stamp, or `log_time_ns` for a type without one.
    pub fn write<M: Recordable>(
        &mut self,
        channel: &mut Channel<M>,
        msg: &M,
        log_time_ns: u64,
    ) -> Result<(), McapError> {
        let publish_time = msg.stamp().map_or(log_time_ns, time_ns);
        self.buf.clear();
        // As rustdds (ros2-client) puts it on the wire: CDR_LE, options zero, the body.
        self.buf.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
        if let Err(e) = to_writer_with_rep_id(&mut self.buf, msg, RepresentationIdentifier::CDR_LE)
        {
            return Err(McapError::Encode {
                path: self.path.clone(),
                topic: channel.topic.clone(),
                reason: e.to_string(),
            });
        }
        channel.sequence = channel.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: channel.id,
            sequence: channel.sequence,
            log_time: log_time_ns,
            publish_time,
        };
        self.writer
            .write_to_known_channel(&header, &self.buf)
            .map_err(|source| McapError::Mcap {
                path: self.path.clone(),
                source,
            })?;
        channel.count += 1;
        Ok(())
    }

    /// Write the summary and footer; returns it with the writer (not flushed).
    pub fn finish_into(mut self) -> Result<(mcap::Summary, W), McapError> {
        let summary = self.writer.finish().map_err(|e| self.mcap_err(e))?;
        Ok((summary, self.writer.into_inner()))
    }
}

#[cfg(test)]
mod tests;
