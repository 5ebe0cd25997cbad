//! [`SerialBoard`]: a [`Source`] reading a finger board over a serial port.
//!
//! The port is opened lazily by the first [`Source::next_events`] call. When
//! a read fails or returns end-of-file (the board was unplugged, the pty
//! master closed) the source reports [`FaultKind::Disconnected`], discards
//! and reports any partial line, and retries opening the path every
//! `reconnect_interval` until it succeeds, then reports
//! [`FaultKind::Reconnected`]. A port that cannot be opened at start-up is
//! reported as `Disconnected` once and retried the same way. Nothing about
//! the device ever ends the source.
//!
//! Each read is timed with the receive clock and handed to the decoder,
//! which stamps every row of it from the board's own clock column mapped
//! onto that host time (see [`softmesh_codec::serial::board_clock`]), so rows read together
//! keep their spacing.
//!
//! Opening goes through a [`PortOpener`], so the reconnect logic can be
//! driven by scripted ports in tests; [`TokioSerialOpener`] is the real one.

use std::io;
use std::time::{SystemTime, UNIX_EPOCH};

use softmesh_codec::serial::csv::{BoardLineDecoder, DecoderStats};
use softmesh_codec::source::{
    Fault, FaultKind, FaultOrigin, Source, SourceError, SourceEvent, SourceInfo,
};
use tokio::io::{AsyncRead, AsyncReadExt};

use super::config::{SerialConfig, SerialConfigError, SerialSettings};

/// Bytes requested per read.
const READ_CHUNK_BYTES: usize = 4096;

/// Opens the byte stream of a serial device.
pub trait PortOpener: Send {
    /// The open port.
    type Port: AsyncRead + Unpin + Send;

    /// Opens `path` at `baud`. Called from within the Tokio runtime.
    fn open(&mut self, path: &str, baud: u32) -> io::Result<Self::Port>;
}

/// Opens real serial devices (and pty slaves) with `tokio-serial`:
/// 8N1, no flow control, raw mode, exclusive access.
#[derive(Debug, Clone, Copy, Default)]
pub struct TokioSerialOpener;

impl PortOpener for TokioSerialOpener {
    type Port = tokio_serial::SerialStream;

    fn open(&mut self, path: &str, baud: u32) -> io::Result<Self::Port> {
        use tokio_serial::SerialPortBuilderExt;
        tokio_serial::new(path, baud)
            .open_native_async()
            .map_err(io::Error::from)
    }
}

/// Host time of a received chunk, ns since the Unix epoch.
pub type ReceiveClock = fn() -> u64;

/// Wall-clock receive time; 0 if the clock is before 1970.
pub fn system_time_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |elapsed| {
            u64::try_from(elapsed.as_nanos()).unwrap_or(u64::MAX)
        })
}

/// State of the link to the device.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Link {
    /// Not opened yet.
    Initial,
    /// Open and read.
    Up,
    /// Lost (or never opened); `Disconnected` was reported.
    Down,
}

/// A finger board on a serial port.
pub struct SerialBoard<O: PortOpener = TokioSerialOpener> {
    settings: SerialSettings,
    opener: O,
    port: Option<O::Port>,
    link: Link,
    decoder: BoardLineDecoder,
    clock: ReceiveClock,
    buffer: Vec<u8>,
    reconnects: u64,
}

impl SerialBoard<TokioSerialOpener> {
    /// A board on a real serial device (opened on first use).
    pub fn new(settings: SerialSettings) -> Self {
        Self::with_opener(settings, TokioSerialOpener)
    }

    /// Validates `config` and builds the board.
    pub fn from_config(config: SerialConfig) -> Result<Self, SerialConfigError> {
        Ok(Self::new(SerialSettings::try_from(config)?))
    }
}

impl<O: PortOpener> SerialBoard<O> {
    /// A board whose port is opened by `opener`.
    pub fn with_opener(settings: SerialSettings, opener: O) -> Self {
        let decoder = BoardLineDecoder::new(
            settings.profile.clone(),
            settings.source.clone(),
            settings.path.clone(),
        );
        Self {
            settings,
            opener,
            port: None,
            link: Link::Initial,
            decoder,
            clock: system_time_ns,
            buffer: vec![0; READ_CHUNK_BYTES],
            reconnects: 0,
        }
    }

    /// Replaces the receive clock (for deterministic timestamps in tests).
    #[must_use]
    pub fn with_clock(mut self, clock: ReceiveClock) -> Self {
        self.clock = clock;
        self
    }

    /// The validated settings.
    pub fn settings(&self) -> &SerialSettings {
        &self.settings
    }

    /// Decoder counters (good rows, faults by kind, ...).
    pub fn decoder_stats(&self) -> &DecoderStats {
        self.decoder.stats()
    }

    /// `true` while the port is open.
    pub fn is_connected(&self) -> bool {
        self.port.is_some()
    }

    /// How many times the port came back after being lost.
    pub fn reconnects(&self) -> u64 {
        self.reconnects
    }

    /// Reads until at least one event was appended.
    async fn read_events(&mut self, out: &mut Vec<SourceEvent>) {
        let start = out.len();
        while out.len() == start {
            match self.port.as_mut() {
                None => self.connect(out).await,
                Some(port) => match port.read(&mut self.buffer).await {
                    Ok(0) => self.lose_link("end of file".to_owned(), out),
                    Ok(read) => {
                        let received_ns = (self.clock)();
                        self.decoder.feed(&self.buffer[..read], received_ns, out);
                    }
                    Err(error) if error.kind() == io::ErrorKind::Interrupted => {}
                    Err(error) => self.lose_link(format!("read failed: {error}"), out),
                },
            }
        }
    }

    /// One attempt to open the port; waits `reconnect_interval` first
    /// unless this is the very first attempt.
    async fn connect(&mut self, out: &mut Vec<SourceEvent>) {
        if self.link != Link::Initial {
            tokio::time::sleep(self.settings.reconnect_interval).await;
        }
        match self.opener.open(&self.settings.path, self.settings.baud) {
            Ok(port) => self.link_up(port, out),
            Err(error) => self.open_failed(&error, out),
        }
    }

    fn link_up(&mut self, port: O::Port, out: &mut Vec<SourceEvent>) {
        tracing::info!(path = %self.settings.path, "serial port open");
        self.port = Some(port);
        if self.link == Link::Down {
            self.reconnects += 1;
            self.push_link_fault(FaultKind::Reconnected, "port reopened".to_owned(), out);
        }
        self.link = Link::Up;
    }

    fn open_failed(&mut self, error: &io::Error, out: &mut Vec<SourceEvent>) {
        if self.link == Link::Initial {
            let detail = format!("cannot open: {error}; retrying");
            self.push_link_fault(FaultKind::Disconnected, detail, out);
            self.link = Link::Down;
        } else {
            tracing::debug!(path = %self.settings.path, %error, "serial port still unavailable");
        }
    }

    /// The port went away: drop it, end the decoder's stream, report.
    fn lose_link(&mut self, why: String, out: &mut Vec<SourceEvent>) {
        self.port = None;
        self.link = Link::Down;
        self.decoder.end_of_stream(out);
        let detail = format!(
            "{why}; retrying every {:?}",
            self.settings.reconnect_interval
        );
        self.push_link_fault(FaultKind::Disconnected, detail, out);
    }

    fn push_link_fault(&self, kind: FaultKind, detail: String, out: &mut Vec<SourceEvent>) {
        tracing::warn!(path = %self.settings.path, kind = kind.as_str(), %detail, "serial link");
        out.push(SourceEvent::Fault(Fault {
            stream: self.settings.path.clone(),
            origin: FaultOrigin::Stream,
            kind,
            line: None,
            detail,
        }));
    }
}

impl<O: PortOpener> Source for SerialBoard<O> {
    fn info(&self) -> SourceInfo {
        let device = self.settings.profile.device();
        SourceInfo {
            name: format!("serial {}", self.settings.path),
            actuator_streams: Vec::new(),
            finger_streams: self
                .settings
                .profile
                .fingers()
                .iter()
                .map(|finger| (device.to_owned(), finger.sensor.clone()))
                .collect(),
        }
    }

    /// Never ends and never fails: device trouble is reported as faults.
    /// Cancel-safe: dropping the future loses no bytes (events are only
    /// appended after a read or open attempt completed).
    async fn next_events(&mut self, out: &mut Vec<SourceEvent>) -> Result<bool, SourceError> {
        self.read_events(out).await;
        Ok(true)
    }
}

#[cfg(test)]
#[path = "port_tests.rs"]
mod tests;
