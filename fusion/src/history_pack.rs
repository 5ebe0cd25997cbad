//! The compact form a history keeps its fused messages in.
//!
//! A 100-joint robot at 100 Hz fuses 2,000 messages a second; ten seconds of
//! them as `FusedMessage` values cost about 1.2 kB a joint cycle (the enum's
//! largest variant, a heap `Vec` of inputs, a `String` per source id). Packed,
//! a pose takes about 233 bytes and a wrench about 93: source ids become
//! indices into the history's [`SourceTable`], input timestamps become
//! varint deltas from the message's own, counts and sequences varints, the
//! calibration id 8 bytes, and every `f64` its 8 exact bytes (NaN and infinities included), so
//! [`unpack`] gives back exactly what [`pack`] was given.
//!
//! Not a wire format: the bytes never leave the process (the schema codec is
//! the only way onto the wire).

use softmesh_schema::{
    ChainPose, ContactState, FingerShape, GraspState, InputRef, JointFrame, JointPose, JointWrench,
    Quality, SegmentState, ShapeClass, ShapeEstimate, SourceId, Stamp,
};

use crate::output::FusedMessage;

/// Most distinct source ids one history indexes; messages naming others are
/// kept unpacked.
pub const MAX_SOURCES: usize = 256;

/// The source ids a history's packed messages refer to, by index.
#[derive(Debug, Clone, Default)]
pub struct SourceTable {
    ids: Vec<SourceId>,
}

impl SourceTable {
    /// The index of `id`, added if new; `None` once the table is full.
    fn index_of(&mut self, id: &SourceId) -> Option<u8> {
        if let Some(i) = self.ids.iter().position(|known| known == id) {
            return u8::try_from(i).ok();
        }
        if self.ids.len() == MAX_SOURCES {
            return None;
        }
        self.ids.push(id.clone());
        u8::try_from(self.ids.len() - 1).ok()
    }

    fn id(&self, index: u8) -> Option<SourceId> {
        self.ids.get(usize::from(index)).cloned()
    }
}

/// `message` packed (its timestamp excepted: the history keeps that beside
/// it), or `None` when one of its source ids no longer fits `sources`.
#[cfg(test)]
pub fn pack(message: &FusedMessage, sources: &mut SourceTable) -> Option<Box<[u8]>> {
    let mut bytes = Vec::with_capacity(256);
    pack_into(message, sources, &mut bytes)?;
    Some(bytes.into_boxed_slice())
}

/// Appends `message` packed to `out` (see [`pack`]); `None`, with `out`
/// partly written, when one of its source ids no longer fits `sources`.
pub fn pack_into(
    message: &FusedMessage,
    sources: &mut SourceTable,
    out: &mut Vec<u8>,
) -> Option<()> {
    let mut w = Writer {
        bytes: out,
        sources,
    };
    let (tag, stamp, inputs, quality) = header_of(message);
    w.u8(tag);
    w.header(stamp, inputs, quality)?;
    w.bytes
        .extend_from_slice(&message.calibration().0.to_le_bytes());
    match message {
        FusedMessage::Pose(m) => {
            w.f64s(&[m.length_m, m.curvature_per_m, m.bend_rad, m.direction_rad]);
            w.f64s(&m.position_m);
            w.f64s(&m.position_std_m);
            m.rotation.iter().for_each(|row| w.f64s(row));
            w.len(m.arc_lengths_m.len());
            w.f64s(&m.arc_lengths_m);
        }
        FusedMessage::Wrench(m) => w.f64s(&[
            m.force_z_n,
            m.torque_x_nm,
            m.torque_y_nm,
            m.force_z_std_n,
            m.torque_x_std_nm,
            m.torque_y_std_nm,
        ]),
        FusedMessage::Shape(m) => {
            w.len(m.segments.len());
            for s in &m.segments {
                w.f64s(&[
                    s.pressure_curvature_per_m,
                    s.resistance_curvature_per_m,
                    s.delta_curvature_per_m,
                ]);
                w.bool(s.held_back);
            }
            w.len(m.centreline_m.len());
            m.centreline_m.iter().for_each(|p| w.f64s(p));
            w.f64s(&m.tip_m);
        }
        FusedMessage::Contact(m) => {
            w.len(m.segments_held_back.len());
            m.segments_held_back.iter().for_each(|&c| w.bool(c));
            w.len(m.delta_curvature_per_m.len());
            w.f64s(&m.delta_curvature_per_m);
            w.bool(m.contact_segment.is_some());
            if let Some(segment) = m.contact_segment {
                w.u8(segment);
            }
            w.bool(m.contact_position_m.is_some());
            if let Some(position) = m.contact_position_m {
                w.f64s(&[position]);
            }
        }
        FusedMessage::Grasp(m) => {
            w.bool(m.contact);
            w.len(m.fingers_in_contact.len());
            m.fingers_in_contact.iter().for_each(|&c| w.bool(c));
            w.bool(m.size_m.is_some());
            if let Some(size) = m.size_m {
                w.f64s(&[size]);
            }
            w.bool(m.shape.is_some());
            if let Some(shape) = m.shape {
                w.u8(class_code(shape.class));
                w.f64s(&[shape.confidence]);
            }
        }
        FusedMessage::Chain(m) => {
            w.len(m.joints.len());
            m.joints.iter().for_each(|f| w.frame(f));
            w.frame(&m.tip);
        }
    }
    Some(())
}

/// The message [`pack`] turned into `bytes`, with its timestamp; `None` if
/// the bytes are not a packed message of this table.
pub fn unpack(bytes: &[u8], timestamp_ns: u64, sources: &SourceTable) -> Option<FusedMessage> {
    let mut r = Reader { bytes, sources };
    let tag = r.u8()?;
    let (stamp, inputs, quality) = r.header(timestamp_ns)?;
    let (calibration, rest) = r.bytes.split_first_chunk::<8>()?;
    let calibration = softmesh_schema::CalibrationId(u64::from_le_bytes(*calibration));
    r.bytes = rest;
    let mut message = match tag {
        0 => {
            let [length_m, curvature_per_m, bend_rad, direction_rad] = r.f64_array()?;
            let position_m = r.f64_array()?;
            let position_std_m = r.f64_array()?;
            let rotation = [r.f64_array()?, r.f64_array()?, r.f64_array()?];
            let n = r.len()?;
            let arc_lengths_m = r.f64_vec(n)?;
            FusedMessage::Pose(JointPose {
                calibration: softmesh_schema::CalibrationId::NONE,
                stamp,
                inputs,
                quality,
                length_m,
                curvature_per_m,
                bend_rad,
                direction_rad,
                position_m,
                position_std_m,
                rotation,
                arc_lengths_m,
            })
        }
        1 => {
            let [force_z_n, torque_x_nm, torque_y_nm, force_z_std_n, torque_x_std_nm, torque_y_std_nm] =
                r.f64_array()?;
            FusedMessage::Wrench(JointWrench {
                calibration: softmesh_schema::CalibrationId::NONE,
                stamp,
                inputs,
                quality,
                force_z_n,
                torque_x_nm,
                torque_y_nm,
                force_z_std_n,
                torque_x_std_nm,
                torque_y_std_nm,
            })
        }
        2 => {
            let n = r.len()?;
            let segments = (0..n)
                .map(|_| {
                    let [p, res, delta] = r.f64_array()?;
                    Some(SegmentState {
                        pressure_curvature_per_m: p,
                        resistance_curvature_per_m: res,
                        delta_curvature_per_m: delta,
                        held_back: r.bool()?,
                    })
                })
                .collect::<Option<Vec<_>>>()?;
            let n = r.len()?;
            let centreline_m = (0..n).map(|_| r.f64_array()).collect::<Option<Vec<_>>>()?;
            let tip_m = r.f64_array()?;
            FusedMessage::Shape(FingerShape {
                calibration: softmesh_schema::CalibrationId::NONE,
                stamp,
                inputs,
                quality,
                segments,
                centreline_m,
                tip_m,
            })
        }
        3 => {
            let n = r.len()?;
            let segments_held_back = r.bool_vec(n)?;
            let n = r.len()?;
            let delta_curvature_per_m = r.f64_vec(n)?;
            let contact_segment = if r.bool()? { Some(r.u8()?) } else { None };
            let contact_position_m = if r.bool()? {
                Some(r.f64_array::<1>()?[0])
            } else {
                None
            };
            FusedMessage::Contact(ContactState {
                calibration: softmesh_schema::CalibrationId::NONE,
                stamp,
                inputs,
                quality,
                segments_held_back,
                delta_curvature_per_m,
                contact_segment,
                contact_position_m,
            })
        }
        4 => {
            let contact = r.bool()?;
            let n = r.len()?;
            let fingers_in_contact = r.bool_vec(n)?;
            let size_m = if r.bool()? {
                Some(r.f64_array::<1>()?[0])
            } else {
                None
            };
            let shape = if r.bool()? {
                let class = class_of(r.u8()?)?;
                let [confidence] = r.f64_array()?;
                Some(ShapeEstimate { class, confidence })
            } else {
                None
            };
            FusedMessage::Grasp(GraspState {
                calibration: softmesh_schema::CalibrationId::NONE,
                stamp,
                inputs,
                quality,
                contact,
                fingers_in_contact,
                size_m,
                shape,
            })
        }
        5 => {
            let n = r.len()?;
            let joints = (0..n).map(|_| r.frame()).collect::<Option<Vec<_>>>()?;
            let tip = r.frame()?;
            FusedMessage::Chain(ChainPose {
                calibration: softmesh_schema::CalibrationId::NONE,
                stamp,
                inputs,
                quality,
                joints,
                tip,
            })
        }
        _ => return None,
    };
    message.set_calibration(calibration);
    r.bytes.is_empty().then_some(message)
}

fn header_of(message: &FusedMessage) -> (u8, &Stamp, &[InputRef], Quality) {
    let tag = match message {
        FusedMessage::Pose(_) => 0,
        FusedMessage::Wrench(_) => 1,
        FusedMessage::Shape(_) => 2,
        FusedMessage::Contact(_) => 3,
        FusedMessage::Grasp(_) => 4,
        FusedMessage::Chain(_) => 5,
    };
    (tag, message.stamp(), message.inputs(), message.quality())
}

fn quality_code(q: Quality) -> u8 {
    match q {
        Quality::Ok => 0,
        Quality::Degraded => 1,
        Quality::Invalid => 2,
    }
}

fn quality_of(code: u8) -> Option<Quality> {
    [Quality::Ok, Quality::Degraded, Quality::Invalid]
        .get(usize::from(code))
        .copied()
}

fn class_code(c: ShapeClass) -> u8 {
    match c {
        ShapeClass::Circle => 0,
        ShapeClass::Triangle => 1,
        ShapeClass::Square => 2,
    }
}

fn class_of(code: u8) -> Option<ShapeClass> {
    [ShapeClass::Circle, ShapeClass::Triangle, ShapeClass::Square]
        .get(usize::from(code))
        .copied()
}

/// Signed distance between two u64 timestamps, exact for any pair (wrapping).
fn zigzag(delta: u64) -> u64 {
    let d = delta as i64;
    ((d << 1) ^ (d >> 63)) as u64
}

fn unzigzag(z: u64) -> u64 {
    ((z >> 1) as i64 ^ -((z & 1) as i64)) as u64
}

struct Writer<'a> {
    bytes: &'a mut Vec<u8>,
    sources: &'a mut SourceTable,
}

impl Writer<'_> {
    fn u8(&mut self, v: u8) {
        self.bytes.push(v);
    }

    fn bool(&mut self, v: bool) {
        self.u8(u8::from(v));
    }

    fn varint(&mut self, mut v: u64) {
        while v >= 0x80 {
            self.bytes.push((v as u8) | 0x80);
            v >>= 7;
        }
        self.bytes.push(v as u8);
    }

    fn len(&mut self, n: usize) {
        self.varint(n as u64);
    }

    fn f64s(&mut self, values: &[f64]) {
        for v in values {
            self.bytes.extend_from_slice(&v.to_le_bytes());
        }
    }

    fn source(&mut self, id: &SourceId) -> Option<()> {
        let index = self.sources.index_of(id)?;
        self.u8(index);
        Some(())
    }

    fn header(&mut self, stamp: &Stamp, inputs: &[InputRef], quality: Quality) -> Option<()> {
        self.source(&stamp.source)?;
        self.varint(stamp.sequence);
        self.u8(quality_code(quality));
        self.len(inputs.len());
        for input in inputs {
            self.source(&input.source)?;
            self.varint(zigzag(input.timestamp_ns.wrapping_sub(stamp.timestamp_ns)));
            self.varint(input.sequence);
        }
        Some(())
    }

    fn frame(&mut self, frame: &JointFrame) {
        self.f64s(&frame.position_m);
        frame.rotation.iter().for_each(|row| self.f64s(row));
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    sources: &'a SourceTable,
}

impl Reader<'_> {
    fn u8(&mut self) -> Option<u8> {
        let (&first, rest) = self.bytes.split_first()?;
        self.bytes = rest;
        Some(first)
    }

    fn bool(&mut self) -> Option<bool> {
        match self.u8()? {
            0 => Some(false),
            1 => Some(true),
            _ => None,
        }
    }

    fn varint(&mut self) -> Option<u64> {
        let mut value = 0u64;
        for shift in (0..64).step_by(7) {
            let byte = self.u8()?;
            value |= u64::from(byte & 0x7f) << shift;
            if byte & 0x80 == 0 {
                return Some(value);
            }
        }
        None
    }

    /// A count, bounded by what is left to read (every element takes ≥ 1 byte).
    fn len(&mut self) -> Option<usize> {
        let n = usize::try_from(self.varint()?).ok()?;
        (n <= self.bytes.len()).then_some(n)
    }

    fn f64(&mut self) -> Option<f64> {
        let (head, rest) = self.bytes.split_first_chunk::<8>()?;
        self.bytes = rest;
        Some(f64::from_le_bytes(*head))
    }

    fn f64_array<const N: usize>(&mut self) -> Option<[f64; N]> {
        let mut out = [0.0; N];
        for v in &mut out {
            *v = self.f64()?;
        }
        Some(out)
    }

    fn f64_vec(&mut self, n: usize) -> Option<Vec<f64>> {
        (0..n).map(|_| self.f64()).collect()
    }

    fn bool_vec(&mut self, n: usize) -> Option<Vec<bool>> {
        (0..n).map(|_| self.bool()).collect()
    }

    fn source(&mut self) -> Option<SourceId> {
        let index = self.u8()?;
        self.sources.id(index)
    }

    fn header(&mut self, timestamp_ns: u64) -> Option<(Stamp, Vec<InputRef>, Quality)> {
        let source = self.source()?;
        let sequence = self.varint()?;
        let quality = quality_of(self.u8()?)?;
        let n = self.len()?;
        let inputs = (0..n)
            .map(|_| {
                Some(InputRef {
                    source: self.source()?,
                    timestamp_ns: timestamp_ns.wrapping_add(unzigzag(self.varint()?)),
                    sequence: self.varint()?,
                })
            })
            .collect::<Option<Vec<_>>>()?;
        Some((Stamp::new(source, timestamp_ns, sequence), inputs, quality))
    }

    fn frame(&mut self) -> Option<JointFrame> {
        Some(JointFrame {
            position_m: self.f64_array()?,
            rotation: [self.f64_array()?, self.f64_array()?, self.f64_array()?],
        })
    }
}

#[cfg(test)]
#[path = "history_pack_tests.rs"]
mod tests;
