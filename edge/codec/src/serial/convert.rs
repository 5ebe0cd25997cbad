//! Conversion of one raw CSV field to SI: ohms for segment columns, pascals
//! for pressure columns.
//!
//! The finger board of the two-finger gripper reads each liquid-metal
//! segment through a voltage divider and an amplifier (the "ratio
//! amplification circuit" of the design paper, Figure 4):
//!
//! ```text
//!  V_s ──[ R_f ]──┬──[ R_s ]── GND        R_s: sensor segment, R_f: fixed resistor
//!                 │
//!                 └─ amplifier (gain G, output offset V_off) ─ ADC (0..=max over 0..V_ref)
//! ```
//!
//! so, for a reading of `counts`:
//!
//! ```text
//! V_adc    = counts / max · V_ref
//! V_sensor = (V_adc − V_off) / G
//! R_s      = R_f · V_sensor / (V_s − V_sensor)
//! ```
//!
//! Only `0 < V_sensor < V_s` is physical; anything else (a saturated or
//! disconnected channel) is rejected, as are counts outside `0..=max` and
//! counts at a rail of the converter (0 or `max` for a divider, `max` for a
//! pressure ADC): there the true value is anywhere beyond the rail, so no
//! offset or gain can turn it into a plausible reading.
//! An industrial resistance acquisition module prints milliohms
//! ([`ColumnConversion::Milliohm`], 0.1 mΩ resolution) or ohms directly.

use serde::{Deserialize, Serialize};
use softmesh_schema::units;
use thiserror::Error;

/// Longest excerpt of a bad field quoted in an error.
const MAX_QUOTED_CHARS: usize = 32;

/// What a column measures once converted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// A segment resistance [Ω].
    Resistance,
    /// A finger chamber pressure relative to ambient [Pa].
    Pressure,
}

impl std::fmt::Display for Quantity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Quantity::Resistance => "resistance",
            Quantity::Pressure => "pressure",
        })
    }
}

/// How one CSV column is turned into an SI value.
///
/// Serialized with a `kind` tag, e.g. in TOML
/// `{ kind = "adc_divider", supply_v = 5.0, fixed_resistor_ohm = 10.0, gain = 20.0, offset_v = -15.0 }`
/// or `{ kind = "milliohm" }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ColumnConversion {
    /// ADC counts of an amplified voltage divider → Ω.
    AdcDivider(AdcDivider),
    /// Milliohms printed by a resistance acquisition module → Ω.
    Milliohm,
    /// Ohms printed directly → Ω.
    Ohm,
    /// Kilopascals relative to ambient → Pa.
    Kilopascal,
    /// ADC counts of a linear pressure sensor → Pa.
    PressureAdc(PressureAdc),
}

/// Parameters of the amplified voltage divider in front of a 10-bit ADC.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdcDivider {
    /// Divider supply voltage V_s [V].
    pub supply_v: f64,
    /// Fixed series resistor R_f [Ω].
    pub fixed_resistor_ohm: f64,
    /// Amplifier gain G (dimensionless, > 0).
    pub gain: f64,
    /// Amplifier output offset V_off [V].
    pub offset_v: f64,
    /// ADC reference voltage V_ref [V]; 5 V on an Arduino Uno.
    #[serde(default = "default_adc_ref_v")]
    pub adc_ref_v: f64,
    /// Largest ADC count; 1023 for a 10-bit ADC.
    #[serde(default = "default_adc_max_count")]
    pub adc_max_count: u32,
}

/// Parameters of a pressure sensor read by an ADC: `kPa = counts · scale + offset`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PressureAdc {
    /// Scale [kPa per count].
    pub kpa_per_count: f64,
    /// Pressure at zero counts [kPa].
    pub offset_kpa: f64,
    /// Largest ADC count; 1023 for a 10-bit ADC.
    #[serde(default = "default_adc_max_count")]
    pub adc_max_count: u32,
}

fn default_adc_ref_v() -> f64 {
    5.0
}

fn default_adc_max_count() -> u32 {
    1023
}

/// Why a raw field could not be converted. The row it came from is dropped.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ConversionError {
    /// The field does not parse as a number.
    #[error("{text:?} is not a number")]
    NotANumber {
        /// The field (truncated to 32 characters).
        text: String,
    },
    /// The field parses but is NaN or infinite (`nan`, `inf`, `1e999`).
    #[error("{text:?} is not a finite number")]
    NotFinite {
        /// The field (truncated to 32 characters).
        text: String,
    },
    /// An ADC reading outside `0..=max`.
    #[error("ADC count {counts} is outside 0..={max}")]
    CountOutOfRange {
        /// The reading.
        counts: f64,
        /// The largest valid count.
        max: u32,
    },
    /// An ADC reading at the converter's rail: the channel is saturated.
    #[error("ADC count {counts} is at the converter's rail (0..={max}): the channel is saturated")]
    Saturated {
        /// The reading.
        counts: f64,
        /// The largest valid count.
        max: u32,
    },
    /// The divider voltage implied by the reading is not strictly between
    /// 0 and the supply: a saturated, shorted or open channel.
    #[error("sensor voltage {sensor_v:.6} V is outside the open interval (0, {supply_v}) V")]
    SensorVoltageOutOfRange {
        /// The computed voltage across the sensor [V].
        sensor_v: f64,
        /// The divider supply [V].
        supply_v: f64,
    },
    /// A directly printed resistance below zero.
    #[error("resistance {value} is negative")]
    NegativeResistance {
        /// The value as printed (Ω or mΩ).
        value: f64,
    },
    /// The SI value does not fit in the sample's `f32`.
    #[error("converted value {value} does not fit in f32")]
    NotRepresentable {
        /// The SI value.
        value: f64,
    },
}

/// A conversion parameter that cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("parameter `{parameter}` = {value} must be {requirement}")]
pub struct ParameterError {
    /// Name of the parameter, as in the configuration.
    pub parameter: &'static str,
    /// Its configured value.
    pub value: f64,
    /// What it must be.
    pub requirement: &'static str,
}

impl ColumnConversion {
    /// What the column measures after conversion.
    pub fn quantity(&self) -> Quantity {
        match self {
            Self::AdcDivider(_) | Self::Milliohm | Self::Ohm => Quantity::Resistance,
            Self::Kilopascal | Self::PressureAdc(_) => Quantity::Pressure,
        }
    }

    /// Checks the parameters once, when the profile is validated.
    pub fn check_parameters(&self) -> Result<(), ParameterError> {
        match self {
            Self::AdcDivider(divider) => divider.check_parameters(),
            Self::PressureAdc(sensor) => sensor.check_parameters(),
            Self::Milliohm | Self::Ohm | Self::Kilopascal => Ok(()),
        }
    }

    /// Converts one raw field to SI: Ω for resistances, Pa for pressures.
    pub fn to_si(&self, field: &str) -> Result<f32, ConversionError> {
        let raw = parse_finite(field)?;
        let si = match self {
            Self::AdcDivider(divider) => divider.resistance_ohm(raw)?,
            Self::Milliohm => units::milliohm_to_ohm(non_negative_resistance(raw)?),
            Self::Ohm => non_negative_resistance(raw)?,
            Self::Kilopascal => units::kpa_to_pa(raw),
            Self::PressureAdc(sensor) => units::kpa_to_pa(sensor.pressure_kpa(raw)?),
        };
        to_f32(si)
    }
}

impl AdcDivider {
    /// Placeholder divider of the two-finger gripper: 5 V supply, 10 Ω fixed
    /// resistor, gain 20 after a −15 V offset, 5 V / 1023-count ADC.
    ///
    /// The offset subtracts most of a ~2 Ω segment's voltage, so the ADC
    /// spans 1.76–2.50 Ω (about 0.7 mΩ per count): the fusion's default
    /// R0 of 2 Ω sits inside it, stretched segments up to R/R0 = 1.25.
    /// These are of the right order for Ω-range liquid-metal segments but
    /// are NOT measured values: calibrate them against the real board.
    pub const GRIPPER_PLACEHOLDER: AdcDivider = AdcDivider {
        supply_v: 5.0,
        fixed_resistor_ohm: 10.0,
        gain: 20.0,
        offset_v: -15.0,
        adc_ref_v: 5.0,
        adc_max_count: 1023,
    };

    /// Voltage at the ADC input for a reading [V].
    pub fn adc_voltage_v(&self, counts: f64) -> f64 {
        counts / f64::from(self.adc_max_count) * self.adc_ref_v
    }

    /// Voltage across the sensor before amplification [V].
    pub fn sensor_voltage_v(&self, counts: f64) -> f64 {
        (self.adc_voltage_v(counts) - self.offset_v) / self.gain
    }

    /// Sensor resistance for a reading [Ω], rejecting unphysical readings.
    pub fn resistance_ohm(&self, counts: f64) -> Result<f64, ConversionError> {
        check_count(counts, self.adc_max_count)?;
        if counts <= 0.0 || counts >= f64::from(self.adc_max_count) {
            return Err(ConversionError::Saturated {
                counts,
                max: self.adc_max_count,
            });
        }
        let sensor_v = self.sensor_voltage_v(counts);
        if !(sensor_v > 0.0 && sensor_v < self.supply_v) {
            return Err(ConversionError::SensorVoltageOutOfRange {
                sensor_v,
                supply_v: self.supply_v,
            });
        }
        Ok(self.fixed_resistor_ohm * sensor_v / (self.supply_v - sensor_v))
    }

    fn check_parameters(&self) -> Result<(), ParameterError> {
        positive("supply_v", self.supply_v)?;
        positive("fixed_resistor_ohm", self.fixed_resistor_ohm)?;
        positive("gain", self.gain)?;
        finite_parameter("offset_v", self.offset_v)?;
        positive("adc_ref_v", self.adc_ref_v)?;
        positive("adc_max_count", f64::from(self.adc_max_count))
    }
}

impl PressureAdc {
    /// Pressure for a reading [kPa].
    /// 0 counts is a reading (ambient on a gauge sensor); the top rail is
    /// a saturated one.
    pub fn pressure_kpa(&self, counts: f64) -> Result<f64, ConversionError> {
        check_count(counts, self.adc_max_count)?;
        if counts >= f64::from(self.adc_max_count) {
            return Err(ConversionError::Saturated {
                counts,
                max: self.adc_max_count,
            });
        }
        Ok(counts * self.kpa_per_count + self.offset_kpa)
    }

    fn check_parameters(&self) -> Result<(), ParameterError> {
        finite_parameter("kpa_per_count", self.kpa_per_count)?;
        finite_parameter("offset_kpa", self.offset_kpa)?;
        positive("adc_max_count", f64::from(self.adc_max_count))
    }
}

/// Parses a field as a finite number.
pub fn parse_finite(field: &str) -> Result<f64, ConversionError> {
    let value: f64 = field.parse().map_err(|_| ConversionError::NotANumber {
        text: quoted(field),
    })?;
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ConversionError::NotFinite {
            text: quoted(field),
        })
    }
}

fn check_count(counts: f64, max: u32) -> Result<(), ConversionError> {
    if (0.0..=f64::from(max)).contains(&counts) {
        Ok(())
    } else {
        Err(ConversionError::CountOutOfRange { counts, max })
    }
}

fn non_negative_resistance(value: f64) -> Result<f64, ConversionError> {
    if value >= 0.0 {
        Ok(value)
    } else {
        Err(ConversionError::NegativeResistance { value })
    }
}

fn to_f32(value: f64) -> Result<f32, ConversionError> {
    // Narrowing is the point: samples carry f32.
    let narrow = value as f32;
    if narrow.is_finite() {
        Ok(narrow)
    } else {
        Err(ConversionError::NotRepresentable { value })
    }
}

fn positive(parameter: &'static str, value: f64) -> Result<(), ParameterError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ParameterError {
            parameter,
            value,
            requirement: "finite and > 0",
        })
    }
}

fn finite_parameter(parameter: &'static str, value: f64) -> Result<(), ParameterError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ParameterError {
            parameter,
            value,
            requirement: "finite",
        })
    }
}

/// The start of `text`, for error messages.
pub(crate) fn quoted(text: &str) -> String {
    text.chars().take(MAX_QUOTED_CHARS).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(actual: f64, expected: f64) -> bool {
        (actual - expected).abs() <= 1e-6 * expected.abs().max(1e-9)
    }

    fn divider() -> ColumnConversion {
        ColumnConversion::AdcDivider(AdcDivider::GRIPPER_PLACEHOLDER)
    }

    #[test]
    fn adc_divider_matches_hand_computed_resistance_at_512_counts() {
        // V_adc = 512/1023·5 = 2.502443792 V; V_s = (2.502443792 + 15)/20
        // = 0.875122190 V; R = 10 · 0.875122190 / (5 − 0.875122190) = 2.121571 Ω.
        let ohm = divider().to_si("512").unwrap();
        assert!(close(f64::from(ohm), 2.121_571_2), "{ohm}");
    }

    #[test]
    fn adc_divider_with_offset_and_custom_reference_matches_hand_computation() {
        let divider = AdcDivider {
            supply_v: 3.3,
            fixed_resistor_ohm: 100.0,
            gain: 10.0,
            offset_v: 0.5,
            adc_ref_v: 3.3,
            adc_max_count: 4095,
        };
        // V_adc = 2048/4095·3.3 = 1.650402930 V; V_s = (1.650402930−0.5)/10
        // = 0.115040293 V; R = 100·0.115040293/(3.3−0.115040293) = 3.611986 Ω.
        let ohm = divider.resistance_ohm(2048.0).unwrap();
        assert!(close(ohm, 3.611_985_8), "{ohm}");
    }

    #[test]
    fn adc_divider_rejects_counts_outside_adc_range() {
        for text in ["-1", "1024", "99999"] {
            assert!(
                matches!(
                    divider().to_si(text),
                    Err(ConversionError::CountOutOfRange { max: 1023, .. })
                ),
                "{text}"
            );
        }
    }

    #[test]
    fn counts_at_a_rail_are_saturated_whatever_the_offset() {
        for offset_v in [0.0, -15.0, 0.5] {
            let d = AdcDivider {
                offset_v,
                ..AdcDivider::GRIPPER_PLACEHOLDER
            };
            for rail in [0.0, 1023.0] {
                assert!(
                    matches!(
                        d.resistance_ohm(rail),
                        Err(ConversionError::Saturated { .. })
                    ),
                    "offset {offset_v} V, {rail} counts: {:?}",
                    d.resistance_ohm(rail)
                );
            }
        }
        let p = PressureAdc {
            kpa_per_count: 0.25,
            offset_kpa: -10.0,
            adc_max_count: 1023,
        };
        assert!(p.pressure_kpa(0.0).is_ok(), "0 counts is ambient");
        assert!(matches!(
            p.pressure_kpa(1023.0),
            Err(ConversionError::Saturated { .. })
        ));
    }

    #[test]
    fn adc_divider_rejects_zero_and_saturated_sensor_voltage() {
        assert!(matches!(
            divider().to_si("0"),
            Err(ConversionError::Saturated { .. })
        ));
        // With an offset above the reading the voltage goes negative.
        let offset = AdcDivider {
            offset_v: 1.0,
            ..AdcDivider::GRIPPER_PLACEHOLDER
        };
        assert!(matches!(
            offset.resistance_ohm(100.0),
            Err(ConversionError::SensorVoltageOutOfRange { .. })
        ));
        // Gain below one lets V_sensor reach the supply: open circuit.
        let unity = AdcDivider {
            gain: 0.5,
            ..AdcDivider::GRIPPER_PLACEHOLDER
        };
        assert!(matches!(
            unity.resistance_ohm(1022.0),
            Err(ConversionError::SensorVoltageOutOfRange { .. })
        ));
    }

    #[test]
    fn milliohm_and_ohm_convert_to_ohm_and_reject_negative() {
        assert_eq!(ColumnConversion::Milliohm.to_si("1500.0").unwrap(), 1.5);
        assert!(close(
            f64::from(ColumnConversion::Milliohm.to_si("256.7").unwrap()),
            0.2567
        ));
        assert_eq!(ColumnConversion::Ohm.to_si("0.25").unwrap(), 0.25);
        assert!(matches!(
            ColumnConversion::Milliohm.to_si("-0.1"),
            Err(ConversionError::NegativeResistance { .. })
        ));
    }

    #[test]
    fn kilopascal_and_pressure_adc_convert_to_pascal() {
        assert_eq!(ColumnConversion::Kilopascal.to_si("87").unwrap(), 87_000.0);
        assert_eq!(
            ColumnConversion::Kilopascal.to_si("-12.5").unwrap(),
            -12_500.0
        );
        let sensor = ColumnConversion::PressureAdc(PressureAdc {
            kpa_per_count: 0.25,
            offset_kpa: -10.0,
            adc_max_count: 1023,
        });
        // 400 · 0.25 − 10 = 90 kPa.
        assert_eq!(sensor.to_si("400").unwrap(), 90_000.0);
        assert!(matches!(
            sensor.to_si("1024"),
            Err(ConversionError::CountOutOfRange { .. })
        ));
    }

    #[test]
    fn non_numbers_and_non_finite_text_are_rejected() {
        for text in ["", "abc", "5x", "0x1F", "1,2"] {
            assert!(
                matches!(
                    divider().to_si(text),
                    Err(ConversionError::NotANumber { .. })
                ),
                "{text:?}"
            );
        }
        for text in ["NaN", "nan", "inf", "-infinity", "1e999"] {
            assert!(
                matches!(
                    ColumnConversion::Kilopascal.to_si(text),
                    Err(ConversionError::NotFinite { .. })
                ),
                "{text:?}"
            );
        }
    }

    #[test]
    fn values_beyond_f32_are_rejected() {
        assert!(matches!(
            ColumnConversion::Ohm.to_si("1e300"),
            Err(ConversionError::NotRepresentable { .. })
        ));
    }

    #[test]
    fn bad_parameters_are_rejected_by_name() {
        let zero_gain = ColumnConversion::AdcDivider(AdcDivider {
            gain: 0.0,
            ..AdcDivider::GRIPPER_PLACEHOLDER
        });
        assert_eq!(zero_gain.check_parameters().unwrap_err().parameter, "gain");
        let no_max = ColumnConversion::AdcDivider(AdcDivider {
            adc_max_count: 0,
            ..AdcDivider::GRIPPER_PLACEHOLDER
        });
        assert_eq!(
            no_max.check_parameters().unwrap_err().parameter,
            "adc_max_count"
        );
        assert!(divider().check_parameters().is_ok());
    }

    #[test]
    fn conversions_deserialize_from_tagged_toml_with_defaults() {
        #[derive(Deserialize)]
        struct Wrapper {
            c: ColumnConversion,
        }
        let parsed: Wrapper = toml::from_str(
            r#"c = { kind = "adc_divider", supply_v = 5.0, fixed_resistor_ohm = 10.0, gain = 20.0, offset_v = -15.0 }"#,
        )
        .unwrap();
        assert_eq!(parsed.c, divider());
        let parsed: Wrapper = toml::from_str(r#"c = { kind = "milliohm" }"#).unwrap();
        assert_eq!(parsed.c, ColumnConversion::Milliohm);
        let typo = toml::from_str::<Wrapper>(
            r#"c = { kind = "adc_divider", supply_v = 5.0, fixed_resistor_ohm = 10.0, gain = 20.0, offset_v = 0.0, gian = 3.0 }"#,
        );
        assert!(typo.is_err());
        assert!(toml::from_str::<Wrapper>(r#"c = { kind = "volt" }"#).is_err());
    }
}
