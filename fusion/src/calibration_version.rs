//! Calibration as versioned data: the content hash every fused message
//! carries ([`calibration_id`]), and [`VersionedCalibration`], a
//! calibration with the text it was read from, as a fusion process serves
//! it on `softmesh/<site>/calibration/<device>`.

use softmesh_schema::CalibrationId;

use crate::calibration_file::{CalibrationFile, CalibrationFileError};
use crate::model::ModelCalibration;

/// The content hash of a resolved calibration: 64-bit FNV-1a of its
/// canonical text (every value, defaults filled in, in declaration order,
/// floats in their shortest exact form), so two files that resolve to the
/// same values (comments, key order, defaults spelled out or not) have the
/// same id, and any changed value changes it. Never [`CalibrationId::NONE`].
/// An identifier, not a signature; stable for a given softmesh release.
pub fn calibration_id(calibration: &ModelCalibration) -> CalibrationId {
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    let canonical = format!("{calibration:?}");
    let hash = canonical
        .bytes()
        .fold(OFFSET, |h, b| (h ^ u64::from(b)).wrapping_mul(PRIME));
    CalibrationId(hash.max(1))
}

/// A calibration, its id, and the file it was read from when known.
#[derive(Debug, Clone, PartialEq)]
pub struct VersionedCalibration {
    /// [`calibration_id`] of `calibration`.
    pub id: CalibrationId,
    pub calibration: ModelCalibration,
    /// The TOML text it was read from (`None`: built in, or built by a
    /// program).
    pub toml: Option<String>,
    /// The parsed file (its JSON form is served).
    pub file: Option<CalibrationFile>,
}

impl VersionedCalibration {
    /// A calibration known only by its values.
    pub fn from_model(calibration: ModelCalibration) -> Self {
        Self {
            id: calibration_id(&calibration),
            calibration,
            toml: None,
            file: None,
        }
    }

    /// Parses and checks a calibration file's text.
    pub fn from_toml(text: &str) -> Result<Self, CalibrationFileError> {
        let file = CalibrationFile::from_toml_str(text)?;
        let calibration = file.resolve()?;
        Ok(Self {
            id: calibration_id(&calibration),
            calibration,
            toml: Some(text.to_owned()),
            file: Some(file),
        })
    }

    /// The recording it was fitted from, when its file says.
    pub fn fitted_from(&self) -> Option<&str> {
        self.file.as_ref()?.fitted_from.as_deref()
    }

    /// Its JSON description for `device`: `{"device", "calibration" (the
    /// id, 16 hex digits), "fitted_from", "toml" (the text, or null),
    /// "file" (the parsed file as JSON, or null)}`.
    pub fn describe(&self, device: &str) -> serde_json::Value {
        serde_json::json!({
            "device": device,
            "calibration": self.id.to_string(),
            "fitted_from": self.fitted_from(),
            "toml": self.toml,
            "file": self.file,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_with_the_same_values_share_an_id_and_any_changed_value_changes_it() {
        let defaults = VersionedCalibration::from_model(ModelCalibration::default());
        let empty = VersionedCalibration::from_toml("").unwrap();
        let spelled = VersionedCalibration::from_toml(
            "# the default, spelled out\nfitted_from = \"run.mcap\"\n[joint]\nactuators = 4\n",
        )
        .unwrap();
        assert_eq!(empty.id, defaults.id);
        assert_eq!(
            spelled.id, defaults.id,
            "comments and provenance are not content"
        );
        assert_eq!(spelled.fitted_from(), Some("run.mcap"));
        let wider =
            VersionedCalibration::from_toml("[joint]\npitch_diameter_m = 0.0580001\n").unwrap();
        assert_ne!(wider.id, defaults.id);
        assert_ne!(defaults.id, CalibrationId::NONE);
    }

    #[test]
    fn a_bad_file_is_refused_with_the_reason() {
        let err = VersionedCalibration::from_toml("[joint]\npitch_diameter_m = -1\n").unwrap_err();
        assert!(err.to_string().contains("pitch"), "{err}");
        assert!(VersionedCalibration::from_toml("[nonsense]\n").is_err());
    }

    #[test]
    fn the_description_names_the_id_the_text_and_the_recording() {
        let text = "fitted_from = \"a.mcap\"\n[joint]\npitch_diameter_m = 0.06\n";
        let v = VersionedCalibration::from_toml(text).unwrap();
        let json = v.describe("j1");
        assert_eq!(json["device"], "j1");
        assert_eq!(json["calibration"], v.id.to_string());
        assert_eq!(json["fitted_from"], "a.mcap");
        assert_eq!(json["toml"], text);
        assert_eq!(json["file"]["joint"]["pitch_diameter_m"], 0.06);
    }
}
