//! The format of a run log, `--log-format csv|mcap`: CSV ([`crate::sim::log`]) or MCAP
//! (`crate::sim::mcap_log`, cargo feature `mcap`), chosen at run time.

use std::path::Path;

use crate::error::Result;
use crate::sim::log::{CsvSink, Log, LogSink};

/// The file format of a run log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LogFormat {
    /// CSV text ([`CsvSink`], [`Log::to_csv`]).
    #[default]
    Csv,
    /// MCAP, ROS 2 profile (`crate::sim::mcap_log`, cargo feature `mcap`).
    Mcap,
}

impl LogFormat {
    /// The format named `csv` or `mcap`.
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "csv" => Some(LogFormat::Csv),
            "mcap" => Some(LogFormat::Mcap),
            _ => None,
        }
    }

    /// The file extension (without the dot).
    pub fn extension(self) -> &'static str {
        match self {
            LogFormat::Csv => "csv",
            LogFormat::Mcap => "mcap",
        }
    }

    /// Whether this build can write the format (MCAP needs the `mcap` feature).
    pub fn available(self) -> bool {
        match self {
            LogFormat::Csv => true,
            LogFormat::Mcap => cfg!(feature = "mcap"),
        }
    }

    /// A streaming sink writing this format to `path` (through a temporary file, in place
    /// when the run finished).
    pub fn create_sink(self, path: &Path) -> Result<Box<dyn LogSink>> {
        match self {
            LogFormat::Csv => Ok(Box::new(CsvSink::create(path)?)),
            #[cfg(feature = "mcap")]
            LogFormat::Mcap => Ok(Box::new(crate::sim::mcap_log::McapSink::create(path)?)),
            #[cfg(not(feature = "mcap"))]
            LogFormat::Mcap => Err(no_mcap()),
        }
    }

    /// The bytes of `log` in this format.
    pub fn log_bytes(self, log: &Log) -> Result<Vec<u8>> {
        match self {
            LogFormat::Csv => Ok(log.to_csv().into_bytes()),
            #[cfg(feature = "mcap")]
            LogFormat::Mcap => crate::sim::mcap_log::log_bytes(log),
            #[cfg(not(feature = "mcap"))]
            LogFormat::Mcap => Err(no_mcap()),
        }
    }
}

/// The error of an MCAP log asked of a build without the `mcap` feature.
#[cfg(not(feature = "mcap"))]
fn no_mcap() -> crate::error::Error {
    crate::error::Error::Numerical(
        "this build writes no MCAP logs: build xrudder with the cargo feature `mcap`".into(),
    )
}
