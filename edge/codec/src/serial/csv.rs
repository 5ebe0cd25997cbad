//! Sans-I/O decoder of a finger board's CSV output.
//!
//! The board prints one header row naming the columns, then one row per
//! sample. [`BoardLineDecoder::feed`] takes bytes in arbitrary chunks (lines
//! may be split anywhere) together with the host receive time and appends
//! [`SourceEvent`]s:
//!
//! * a data row → one [`SourceEvent::Resistance`] per finger;
//! * anything wrong → one [`SourceEvent::Fault`] with the 1-based line
//!   number, and the decoder carries on with the next line.
//!
//! | input                                        | fault kind                    |
//! |----------------------------------------------|-------------------------------|
//! | row before any usable header                 | `MissingHeader`               |
//! | header-like row lacking a needed column      | `MissingHeader` (names them)  |
//! | row with a different number of fields        | `ColumnCount`                 |
//! | non-numeric, NaN/inf or out-of-range field   | `InvalidValue` (row dropped)  |
//! | a different header mid-stream                | `HeaderChange` (new layout used) |
//! | line > 1024 bytes, non-UTF-8 bytes           | `MalformedLine`               |
//! | unterminated line at [`end_of_stream`]       | `MalformedLine`               |
//! | `t_ms` far from the board clock estimate     | `ClockOutlier` (row kept, receive-time stamp) |
//! | `t_ms` restarted on a new timeline, no header | `ClockRebase` (after 2 `ClockOutlier`s) |
//!
//! The same header repeated means the board rebooted; it is logged and
//! counted in [`DecoderStats::header_repeats`], not a fault, and the board
//! clock estimate restarts. Blank lines are ignored. A line counts as a
//! header when every field is a column name (`[A-Za-z_][A-Za-z0-9_]*` that
//! is not a number word such as `nan`).
//!
//! **Stamps.** With a `timestamp_column` (the board's `t_ms`), each row is
//! stamped with its board time mapped onto the host clock by a
//! [`BoardClock`] (see [`super::board_clock`]): the rows of one chunk come
//! out as far apart as the board printed them, not all at the chunk's
//! receive time. A row whose `t_ms` the estimate rejects is kept, stamped
//! one board step after the row before it (at most its receive time) and reported as `ClockOutlier`; a board clock
//! that restarted without a new header is reported as `ClockRebase`.
//! Without a timestamp column every row is stamped with its receive time.
//! Both fingers of a row carry the same stamp, source and sequence (the
//! row's number among the good rows), which is how the fusion pairs them.
//!
//! **Origins.** A fault names the finger streams it concerns
//! ([`FaultOrigin::Sensors`]): an `InvalidValue` names the finger(s) whose
//! segment or pressure column was bad (every finger for a bad `t_ms`);
//! faults about a line as a whole or the board clock name the port
//! ([`FaultOrigin::Stream`]).
//!
//! [`end_of_stream`]: BoardLineDecoder::end_of_stream

use std::collections::BTreeMap;

use softmesh_schema::{ResistanceSample, SampleStatus, SourceId, Stamp};

use super::board_clock::{BoardClock, BoardClockStats, ClockNote, RowTime};
use super::convert::{parse_finite, quoted, ColumnConversion};
use super::lines::{Line, LineContent, LineFramer};
use super::profile::{is_column_name, BoardProfile};
use crate::source::{Fault, FaultKind, FaultOrigin, SourceEvent};

/// Counters kept by a decoder since it was created.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct DecoderStats {
    /// Data rows turned into samples.
    pub good_rows: u64,
    /// Faults reported, by kind.
    pub faults: BTreeMap<FaultKind, u64>,
    /// Times the current header was printed again (board reboots).
    pub header_repeats: u64,
    /// The board clock estimate: rows mapped, wraps, outliers, re-bases.
    pub board_clock: BoardClockStats,
    /// Unterminated lines dropped at the end of a stream.
    pub partial_lines_discarded: u64,
}

impl DecoderStats {
    /// Faults of one kind.
    pub fn faults_of(&self, kind: FaultKind) -> u64 {
        self.faults.get(&kind).copied().unwrap_or(0)
    }
}

/// Decodes a board's byte stream into samples and faults.
#[derive(Debug)]
pub struct BoardLineDecoder {
    framer: LineFramer,
    rows: RowDecoder,
}

impl BoardLineDecoder {
    /// A decoder for `profile`; samples carry `source`, faults name `stream`
    /// (the port path or board id).
    pub fn new(profile: BoardProfile, source: SourceId, stream: impl Into<String>) -> Self {
        Self {
            framer: LineFramer::new(),
            rows: RowDecoder::new(profile, source, stream.into()),
        }
    }

    /// Decodes `bytes` received at `received_ns` (host time, ns since the
    /// Unix epoch). The rows completed by this chunk are stamped once all
    /// of them were seen: from their board times when the profile has a
    /// timestamp column (see the module docs), else with `received_ns`.
    pub fn feed(&mut self, bytes: &[u8], received_ns: u64, out: &mut Vec<SourceEvent>) {
        let mut input = bytes;
        while let Some(line) = self.framer.next_line(&mut input) {
            self.rows.decode_line(line, received_ns, out);
        }
        self.rows.stamp_pending(out);
    }

    /// The stream ended (disconnect): an unterminated line is discarded and
    /// reported, and line numbers restart at 1. The header layout and the
    /// sequence counters are kept, so a board that comes back without
    /// printing its header again still decodes.
    pub fn end_of_stream(&mut self, out: &mut Vec<SourceEvent>) {
        if let Some(partial) = self.framer.reset() {
            self.rows.stats.partial_lines_discarded += 1;
            let detail = format!(
                "unterminated line ({} bytes buffered) discarded at end of stream",
                partial.bytes
            );
            self.rows
                .fault(FaultKind::MalformedLine, partial.number, detail, out);
        }
    }

    /// Counters since creation.
    pub fn stats(&self) -> &DecoderStats {
        &self.rows.stats
    }

    /// The header currently in use, if one was seen.
    pub fn header(&self) -> Option<&[String]> {
        self.rows.layout.as_ref().map(|layout| &layout.header[..])
    }

    /// The profile being decoded.
    pub fn profile(&self) -> &BoardProfile {
        &self.rows.profile
    }
}

/// Field positions of the profile's columns in the current header.
#[derive(Debug, Clone)]
struct Layout {
    header: Vec<String>,
    fingers: Vec<FingerFields>,
    clock: Option<usize>,
}

#[derive(Debug, Clone)]
struct FingerFields {
    segments: Vec<usize>,
    pressure: usize,
}

/// Turns framed lines into events; everything after framing.
#[derive(Debug)]
struct RowDecoder {
    profile: BoardProfile,
    source: SourceId,
    stream: String,
    layout: Option<Layout>,
    /// Sequence of the next good row, shared by all its fingers.
    next_sequence: u64,
    clock: BoardClock,
    /// Rows of the current chunk waiting for their board-clock stamp.
    pending: Vec<PendingStamp>,
    stats: DecoderStats,
}

/// The samples of one row, at `out[first..first + count]`, to be stamped
/// once the chunk is judged.
#[derive(Debug, Clone, Copy)]
struct PendingStamp {
    first: usize,
    count: usize,
    time: PendingTime,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum PendingTime {
    /// From board time `board_ns` of timeline `epoch`.
    Board { board_ns: i128, epoch: u64 },
    /// Its board time was rejected: one board step after the row before,
    /// at most its receive time ([`BoardClock::stamp_rejected`]).
    Rejected { received_ns: u64 },
}

/// The SI values of one good row.
struct ConvertedRow {
    board_clock: Option<f64>,
    fingers: Vec<FingerValues>,
}

struct FingerValues {
    resistances_ohm: Vec<f32>,
    pressure_pa: f32,
}

/// A field that failed conversion.
struct FieldError {
    column: String,
    reason: String,
    /// Indices of the fingers it feeds (all of them for the clock column).
    fingers: Vec<usize>,
}

impl RowDecoder {
    fn new(profile: BoardProfile, source: SourceId, stream: String) -> Self {
        Self {
            profile,
            source,
            stream,
            layout: None,
            next_sequence: 0,
            clock: BoardClock::new(),
            pending: Vec::new(),
            stats: DecoderStats::default(),
        }
    }

    /// Stamps the rows of the chunk just decoded from their board times,
    /// with the offset estimate that includes all of them.
    fn stamp_pending(&mut self, out: &mut [SourceEvent]) {
        for row in self.pending.drain(..) {
            let stamp = match row.time {
                PendingTime::Board { board_ns, epoch } => self.clock.stamp(board_ns, epoch),
                PendingTime::Rejected { received_ns } => self.clock.stamp_rejected(received_ns),
            };
            for event in &mut out[row.first..row.first + row.count] {
                if let SourceEvent::Resistance { sample, .. } = event {
                    sample.stamp.timestamp_ns = stamp;
                }
            }
        }
        self.stats.board_clock = self.clock.stats();
    }

    fn decode_line(&mut self, line: Line<'_>, received_ns: u64, out: &mut Vec<SourceEvent>) {
        let bytes = match line.content {
            LineContent::Bytes(bytes) => bytes,
            LineContent::Overlong => {
                let detail = format!(
                    "line longer than {} bytes; skipped to the next newline",
                    super::lines::MAX_LINE_BYTES
                );
                return self.fault(FaultKind::MalformedLine, line.number, detail, out);
            }
        };
        match std::str::from_utf8(bytes) {
            Ok(text) => self.decode_text(line.number, text, received_ns, out),
            Err(error) => {
                let detail = format!(
                    "not UTF-8: invalid byte at offset {} of {}",
                    error.valid_up_to(),
                    bytes.len()
                );
                self.fault(FaultKind::MalformedLine, line.number, detail, out);
            }
        }
    }

    fn decode_text(
        &mut self,
        number: u64,
        text: &str,
        received_ns: u64,
        out: &mut Vec<SourceEvent>,
    ) {
        let text = text.trim();
        if text.is_empty() {
            return;
        }
        let fields: Vec<&str> = text.split(',').map(str::trim).collect();
        if is_header(&fields) {
            self.decode_header(number, &fields, out);
        } else {
            self.decode_row(number, &fields, received_ns, out);
        }
    }

    fn decode_header(&mut self, number: u64, fields: &[&str], out: &mut Vec<SourceEvent>) {
        let layout = match self.layout_for(fields) {
            Ok(layout) => layout,
            Err(detail) => return self.fault(FaultKind::MissingHeader, number, detail, out),
        };
        self.clock.restart();
        match &self.layout {
            Some(current) if current.header == layout.header => {
                self.stats.header_repeats += 1;
                tracing::info!(stream = %self.stream, line = number, "header repeated: board rebooted");
            }
            Some(current) => {
                let detail = format!(
                    "header changed from [{}] to [{}]; using the new layout",
                    current.header.join(","),
                    layout.header.join(",")
                );
                self.layout = Some(layout);
                self.fault(FaultKind::HeaderChange, number, detail, out);
            }
            None => {
                tracing::debug!(stream = %self.stream, header = %fields.join(","), "header");
                self.layout = Some(layout);
            }
        }
    }

    /// Locates every profile column in a header, or says which are missing
    /// or ambiguous.
    fn layout_for(&self, fields: &[&str]) -> Result<Layout, String> {
        let required = self.profile.required_columns();
        let missing: Vec<&str> = required
            .iter()
            .copied()
            .filter(|column| !fields.contains(column))
            .collect();
        if !missing.is_empty() {
            return Err(format!(
                "header-like line [{}] lacks column(s) {}",
                quoted(&fields.join(",")),
                missing.join(", ")
            ));
        }
        let doubled: Vec<&str> = required
            .iter()
            .copied()
            .filter(|column| fields.iter().filter(|f| *f == column).count() > 1)
            .collect();
        if !doubled.is_empty() {
            return Err(format!(
                "header names column(s) {} twice",
                doubled.join(", ")
            ));
        }
        let position = |column: &str| fields.iter().position(|f| *f == column).unwrap_or(0);
        Ok(Layout {
            header: fields.iter().map(|f| (*f).to_owned()).collect(),
            fingers: self
                .profile
                .fingers()
                .iter()
                .map(|finger| FingerFields {
                    segments: finger.segments.iter().map(|c| position(&c.name)).collect(),
                    pressure: position(&finger.pressure.name),
                })
                .collect(),
            clock: self.profile.timestamp_column().map(position),
        })
    }

    fn decode_row(
        &mut self,
        number: u64,
        fields: &[&str],
        received_ns: u64,
        out: &mut Vec<SourceEvent>,
    ) {
        let converted = match &self.layout {
            None => Err((FaultKind::MissingHeader, self.missing_header_detail())),
            Some(layout) if fields.len() != layout.header.len() => Err((
                FaultKind::ColumnCount,
                format!(
                    "{} field(s), the header has {}",
                    fields.len(),
                    layout.header.len()
                ),
            )),
            Some(layout) => Ok(convert_row(&self.profile, layout, fields)),
        };
        match converted {
            Ok(Ok(row)) => self.publish_row(number, row, received_ns, out),
            Ok(Err(errors)) => {
                let detail = errors
                    .iter()
                    .map(|e| format!("{}: {}", e.column, e.reason))
                    .collect::<Vec<_>>()
                    .join("; ");
                let origin = self.fingers_origin(&errors);
                self.fault_from(
                    FaultKind::InvalidValue,
                    origin,
                    number,
                    format!("row dropped: {detail}"),
                    out,
                );
            }
            Err((kind, detail)) => self.fault(kind, number, detail, out),
        }
    }

    fn missing_header_detail(&self) -> String {
        let columns: Vec<&str> = self.profile.required_columns().into_iter().collect();
        format!("data before any header naming {}", columns.join(","))
    }

    /// The finger streams named by the bad fields of a row.
    fn fingers_origin(&self, errors: &[FieldError]) -> FaultOrigin {
        let mut fingers: Vec<usize> = errors.iter().flat_map(|e| e.fingers.clone()).collect();
        fingers.sort_unstable();
        fingers.dedup();
        let device = self.profile.device();
        FaultOrigin::Sensors(
            fingers
                .into_iter()
                .map(|i| (device.to_owned(), self.profile.fingers()[i].sensor.clone()))
                .collect(),
        )
    }

    fn publish_row(
        &mut self,
        number: u64,
        row: ConvertedRow,
        received_ns: u64,
        out: &mut Vec<SourceEvent>,
    ) {
        let time = match row.board_clock {
            Some(t_ms) => self.judge_board_clock(number, received_ns, t_ms, out),
            None => RowTime::Received,
        };
        let pending = match (time, row.board_clock) {
            (RowTime::Board { board_ns, epoch }, _) => Some(PendingTime::Board { board_ns, epoch }),
            (RowTime::Received, Some(_)) => Some(PendingTime::Rejected { received_ns }),
            // No board clock column: every row keeps its receive time.
            (RowTime::Received, None) => None,
        };
        if let Some(time) = pending {
            self.pending.push(PendingStamp {
                first: out.len(),
                count: row.fingers.len(),
                time,
            });
        }
        self.stats.good_rows += 1;
        let sequence = self.next_sequence;
        self.next_sequence += 1;
        let device = self.profile.device().to_owned();
        for (index, finger) in row.fingers.into_iter().enumerate() {
            out.push(SourceEvent::Resistance {
                device: device.clone(),
                sensor: self.profile.fingers()[index].sensor.clone(),
                sample: ResistanceSample {
                    stamp: Stamp::new(self.source.clone(), received_ns, sequence),
                    resistances_ohm: finger.resistances_ohm,
                    pressure_pa: finger.pressure_pa,
                    status: SampleStatus::VALID,
                },
            });
        }
    }

    /// Runs the row's board time through the clock estimate; reports an
    /// outlier or a re-base as a fault of the port.
    fn judge_board_clock(
        &mut self,
        number: u64,
        received_ns: u64,
        t_ms: f64,
        out: &mut Vec<SourceEvent>,
    ) -> RowTime {
        let (time, note) = self.clock.judge(received_ns, t_ms);
        match note {
            ClockNote::Steady => {}
            ClockNote::Wrapped => {
                tracing::info!(stream = %self.stream, line = number, t_ms, "board clock wrapped");
            }
            ClockNote::Outlier(detail) => {
                self.fault(FaultKind::ClockOutlier, number, detail, out);
            }
            ClockNote::Rebased(detail) => {
                self.fault(FaultKind::ClockRebase, number, detail, out);
            }
            ClockNote::Retracted {
                board_ns,
                epoch,
                detail,
            } => {
                // Still in this chunk: it is stamped as a rejected row.
                let suspect = PendingTime::Board { board_ns, epoch };
                if let Some(at) = self.pending.iter().rposition(|p| p.time == suspect) {
                    let first = self.pending[at].first;
                    let received_ns = match &out[first] {
                        SourceEvent::Resistance { sample, .. } => sample.stamp.timestamp_ns,
                        _ => received_ns,
                    };
                    self.pending[at].time = PendingTime::Rejected { received_ns };
                }
                self.fault(FaultKind::ClockOutlier, number, detail, out);
            }
        }
        time
    }

    /// A fault of the port as a whole.
    fn fault(&mut self, kind: FaultKind, line: u64, detail: String, out: &mut Vec<SourceEvent>) {
        self.fault_from(kind, FaultOrigin::Stream, line, detail, out);
    }

    fn fault_from(
        &mut self,
        kind: FaultKind,
        origin: FaultOrigin,
        line: u64,
        detail: String,
        out: &mut Vec<SourceEvent>,
    ) {
        *self.stats.faults.entry(kind).or_insert(0) += 1;
        tracing::debug!(stream = %self.stream, line, kind = kind.as_str(), %detail, "bad serial input");
        out.push(SourceEvent::Fault(Fault {
            stream: self.stream.clone(),
            origin,
            kind,
            line: Some(line),
            detail,
        }));
    }
}

/// Converts every field the profile uses; all errors of the row are
/// collected so the fault names each bad column.
fn convert_row(
    profile: &BoardProfile,
    layout: &Layout,
    fields: &[&str],
) -> Result<ConvertedRow, Vec<FieldError>> {
    let mut errors = Vec::new();
    let every_finger: Vec<usize> = (0..layout.fingers.len()).collect();
    let board_clock = layout.clock.and_then(|at| {
        parse_finite(fields[at])
            .map_err(|e| errors.push(field_error(&layout.header[at], e, every_finger.clone())))
            .ok()
    });
    let mut fingers = Vec::with_capacity(layout.fingers.len());
    for (index, (columns, positions)) in profile.fingers().iter().zip(&layout.fingers).enumerate() {
        let mut convert = |at: usize, conversion: &ColumnConversion| {
            conversion
                .to_si(fields[at])
                .map_err(|e| errors.push(field_error(&layout.header[at], e, vec![index])))
                .unwrap_or(f32::NAN)
        };
        let resistances_ohm: Vec<f32> = columns
            .segments
            .iter()
            .zip(&positions.segments)
            .map(|(column, &at)| convert(at, &column.conversion))
            .collect();
        let pressure_pa = convert(positions.pressure, &columns.pressure.conversion);
        fingers.push(FingerValues {
            resistances_ohm,
            pressure_pa,
        });
    }
    if errors.is_empty() {
        Ok(ConvertedRow {
            board_clock,
            fingers,
        })
    } else {
        Err(errors)
    }
}

fn field_error(column: &str, error: impl std::fmt::Display, fingers: Vec<usize>) -> FieldError {
    FieldError {
        column: column.to_owned(),
        reason: error.to_string(),
        fingers,
    }
}

/// A header has only column names (number words like `nan` are not names).
fn is_header(fields: &[&str]) -> bool {
    fields
        .iter()
        .all(|field| is_column_name(field) && field.parse::<f64>().is_err())
}

#[cfg(test)]
#[path = "csv_tests.rs"]
mod tests;

#[cfg(test)]
#[path = "csv_clock_tests.rs"]
mod clock_tests;
