//! The vectors of fused messages already handed out, kept for the
//! messages made next: in steady state a joint update takes its pose's and
//! wrench's `inputs` and `arc_lengths_m` from here and allocates none.

use softmesh_schema::InputRef;

use crate::output::FusedMessage;

/// Most vectors of each sort kept: a few bus cycles' worth of messages;
/// more are freed (a burst is not held on to).
pub const MAX_SPARE_VECTORS: usize = 1024;

/// Emptied vectors of handed-out messages.
#[derive(Debug, Default)]
pub(crate) struct Recycled {
    inputs: Vec<Vec<InputRef>>,
    floats: Vec<Vec<f64>>,
}

impl Recycled {
    /// An empty `inputs` vector, with room if one was recycled.
    pub fn inputs(&mut self) -> Vec<InputRef> {
        self.inputs.pop().unwrap_or_default()
    }

    /// An empty vector of numbers, with room if one was recycled.
    pub fn floats(&mut self) -> Vec<f64> {
        self.floats.pop().unwrap_or_default()
    }

    /// Keeps the vectors of a message that was handed out.
    pub fn recycle(&mut self, message: FusedMessage) {
        let (inputs, floats) = message.into_parts();
        keep(&mut self.inputs, inputs);
        if let Some(floats) = floats {
            keep(&mut self.floats, floats);
        }
    }

    /// Vectors kept, of each sort.
    #[cfg(test)]
    pub fn spare(&self) -> (usize, usize) {
        (self.inputs.len(), self.floats.len())
    }
}

fn keep<T>(spare: &mut Vec<Vec<T>>, mut vector: Vec<T>) {
    if vector.capacity() > 0 && spare.len() < MAX_SPARE_VECTORS {
        vector.clear();
        spare.push(vector);
    }
}

#[cfg(test)]
mod tests {
    use softmesh_schema::{JointWrench, SourceId, Stamp};

    use super::*;

    fn wrench(inputs: usize) -> FusedMessage {
        let source = SourceId::new("s").unwrap();
        let input = InputRef::from(&Stamp::new(source.clone(), 1, 1));
        FusedMessage::Wrench(JointWrench {
            calibration: softmesh_schema::CalibrationId::NONE,
            stamp: Stamp::new(source, 1, 1),
            inputs: vec![input; inputs],
            quality: softmesh_schema::Quality::Ok,
            force_z_n: 0.0,
            torque_x_nm: 0.0,
            torque_y_nm: 0.0,
            force_z_std_n: 0.0,
            torque_x_std_nm: 0.0,
            torque_y_std_nm: 0.0,
        })
    }

    #[test]
    fn a_recycled_vector_comes_back_empty_with_its_room() {
        let mut recycled = Recycled::default();
        recycled.recycle(wrench(8));
        let inputs = recycled.inputs();
        assert!(inputs.is_empty());
        assert!(inputs.capacity() >= 8);
        assert_eq!(recycled.spare(), (0, 0));
    }

    #[test]
    fn no_more_than_the_bound_is_kept() {
        let mut recycled = Recycled::default();
        for _ in 0..MAX_SPARE_VECTORS + 10 {
            recycled.recycle(wrench(1));
        }
        assert_eq!(recycled.spare(), (MAX_SPARE_VECTORS, 0));
        // An empty vector has nothing worth keeping.
        let mut recycled = Recycled::default();
        recycled.recycle(wrench(0));
        assert_eq!(recycled.spare(), (0, 0));
    }
}
