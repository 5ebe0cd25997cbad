//! Schema validation: the [`Validate`] trait, the helpers message types use
//! to implement it, and the bounded-collection deserializers that stop an
//! over-long length prefix before anything is allocated for it.

use std::cell::RefCell;
use std::fmt;
use std::marker::PhantomData;

use serde::de::{self, Deserialize, Deserializer, SeqAccess, Visitor};

use crate::error::SchemaError;

/// Checks every schema rule that the type system cannot express: float
/// finiteness, collection and string bounds, value ranges.
///
/// The codec calls this before encoding and after decoding, so a message
/// that passed through [`crate::codec`] always satisfies it.
pub trait Validate {
    /// `Ok(())` if the value obeys the schema, otherwise the first violation.
    fn validate(&self) -> Result<(), SchemaError>;
}

/// Fails with [`SchemaError::NonFinite`] unless `value` is finite.
pub(crate) fn finite(field: &str, value: f64) -> Result<(), SchemaError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(SchemaError::NonFinite {
            field: field.to_owned(),
        })
    }
}

/// Checks each element; the error names the element as `field[i]`.
pub(crate) fn finite_each(
    field: &str,
    values: impl IntoIterator<Item = f64>,
) -> Result<(), SchemaError> {
    match values.into_iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(SchemaError::NonFinite {
            field: format!("{field}[{i}]"),
        }),
    }
}

/// Checks each element of a list of fixed-size rows (a row-major matrix or a
/// list of points); errors name `field[i][j]`.
pub(crate) fn finite_rows<const N: usize>(
    field: &str,
    rows: &[[f64; N]],
) -> Result<(), SchemaError> {
    for (i, row) in rows.iter().enumerate() {
        if let Some(j) = row.iter().position(|v| !v.is_finite()) {
            return Err(SchemaError::NonFinite {
                field: format!("{field}[{i}][{j}]"),
            });
        }
    }
    Ok(())
}

/// Fails unless `min <= len <= max`.
pub(crate) fn len_within(
    field: &str,
    len: usize,
    min: usize,
    max: usize,
) -> Result<(), SchemaError> {
    if len < min {
        Err(SchemaError::TooShort {
            field: field.to_owned(),
            min,
            actual: len,
        })
    } else if len > max {
        Err(SchemaError::TooLong {
            field: field.to_owned(),
            max,
            actual: len,
        })
    } else {
        Ok(())
    }
}

/// Fails unless `value` is finite and within `[min, max]`.
pub(crate) fn in_range(field: &str, value: f64, min: f64, max: f64) -> Result<(), SchemaError> {
    finite(field, value)?;
    if (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(SchemaError::OutOfRange {
            field: field.to_owned(),
            value,
            min,
            max,
        })
    }
}

/// Validates each element, prefixing errors with `field[i].`.
pub(crate) fn each<T>(
    field: &str,
    items: &[T],
    check: impl Fn(&T) -> Result<(), SchemaError>,
) -> Result<(), SchemaError> {
    items
        .iter()
        .enumerate()
        .try_for_each(|(i, item)| check(item).map_err(|e| e.within(field, i)))
}

// ---------------------------------------------------------------------------
// Structured errors across serde.
//
// Serde only lets a `Deserialize` impl report errors as text, and postcard
// drops that text entirely. To keep decode errors structured, the schema's
// own deserializers record the `SchemaError` here before failing; the codec
// takes it back out when the format reports a custom error.
// ---------------------------------------------------------------------------

thread_local! {
    static RECORDED: RefCell<Option<SchemaError>> = const { RefCell::new(None) };
}

/// Records `err` for the codec and turns it into a serde error.
pub(crate) fn de_error<E: de::Error>(err: SchemaError) -> E {
    let e = E::custom(&err);
    RECORDED.with(|r| *r.borrow_mut() = Some(err));
    e
}

/// Takes the last error recorded by [`de_error`] on this thread.
pub(crate) fn take_recorded() -> Option<SchemaError> {
    RECORDED.with(|r| r.borrow_mut().take())
}

/// Deserializes a `Vec<T>` of at most `max` elements.
///
/// A declared length above `max` is rejected before any element is read or
/// any memory is reserved; the initial capacity never exceeds `max`, and the
/// element count is enforced even when the format gives no length up front.
pub(crate) fn bounded_vec<'de, D, T>(
    deserializer: D,
    field: &'static str,
    max: usize,
) -> Result<Vec<T>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    struct BoundedVisitor<T> {
        field: &'static str,
        max: usize,
        marker: PhantomData<T>,
    }

    impl<'de, T: Deserialize<'de>> Visitor<'de> for BoundedVisitor<T> {
        type Value = Vec<T>;

        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            write!(f, "a sequence of at most {} elements", self.max)
        }

        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<T>, A::Error> {
            let too_long = |actual| SchemaError::TooLong {
                field: self.field.to_owned(),
                max: self.max,
                actual,
            };
            let hint = seq.size_hint();
            if let Some(declared) = hint {
                if declared > self.max {
                    return Err(de_error(too_long(declared)));
                }
            }
            let mut out = Vec::with_capacity(hint.unwrap_or(0).min(self.max));
            while let Some(item) = seq.next_element()? {
                if out.len() == self.max {
                    return Err(de_error(too_long(self.max + 1)));
                }
                out.push(item);
            }
            Ok(out)
        }
    }

    deserializer.deserialize_seq(BoundedVisitor {
        field,
        max,
        marker: PhantomData,
    })
}

/// Defines a `deserialize_with` function for a bounded `Vec` field.
macro_rules! bounded_field {
    ($(#[$doc:meta])* $name:ident, $field:literal, $max:expr) => {
        $(#[$doc])*
        pub(crate) fn $name<'de, D, T>(deserializer: D) -> Result<Vec<T>, D::Error>
        where
            D: serde::Deserializer<'de>,
            T: serde::Deserialize<'de>,
        {
            $crate::validate::bounded_vec(deserializer, $field, $max)
        }
    };
}
pub(crate) use bounded_field;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finite_each_names_the_first_bad_index() {
        let err = finite_each("arc_lengths_m", [1.0, f64::NAN, f64::INFINITY]).unwrap_err();
        assert_eq!(err.field(), Some("arc_lengths_m[1]"));
    }

    #[test]
    fn finite_rows_names_row_and_column() {
        let mut m = [[0.0; 3]; 3];
        m[2][1] = f64::NEG_INFINITY;
        let err = finite_rows("rotation", &m).unwrap_err();
        assert_eq!(err.field(), Some("rotation[2][1]"));
    }

    #[test]
    fn len_within_reports_bound_and_actual() {
        assert_eq!(
            len_within("segments", 17, 1, 16),
            Err(SchemaError::TooLong {
                field: "segments".into(),
                max: 16,
                actual: 17
            })
        );
        assert_eq!(
            len_within("segments", 0, 1, 16),
            Err(SchemaError::TooShort {
                field: "segments".into(),
                min: 1,
                actual: 0
            })
        );
        assert_eq!(len_within("segments", 16, 1, 16), Ok(()));
    }

    #[test]
    fn in_range_rejects_nan_as_non_finite_and_outside_as_out_of_range() {
        assert!(matches!(
            in_range("confidence", f64::NAN, 0.0, 1.0),
            Err(SchemaError::NonFinite { .. })
        ));
        assert!(matches!(
            in_range("confidence", 1.5, 0.0, 1.0),
            Err(SchemaError::OutOfRange { .. })
        ));
        assert_eq!(in_range("confidence", 1.0, 0.0, 1.0), Ok(()));
    }

    #[test]
    fn nested_errors_carry_the_full_field_path() {
        let err = finite("position_m[1]", f64::NAN)
            .unwrap_err()
            .within("joints", 3);
        assert_eq!(err.field(), Some("joints[3].position_m[1]"));
        let err = finite("confidence", f64::NAN)
            .unwrap_err()
            .in_field("shape");
        assert_eq!(err.field(), Some("shape.confidence"));
    }

    #[test]
    fn bounded_vec_rejects_long_json_arrays_with_structured_error() {
        #[derive(serde::Deserialize, Debug)]
        struct Holder {
            #[serde(deserialize_with = "three")]
            v: Vec<u8>,
        }
        bounded_field!(three, "v", 3);
        let _ = take_recorded();
        let ok: Holder = serde_json::from_str(r#"{"v":[1,2,3]}"#).unwrap();
        assert_eq!(ok.v, [1, 2, 3]);
        assert!(serde_json::from_str::<Holder>(r#"{"v":[1,2,3,4]}"#).is_err());
        assert_eq!(
            take_recorded(),
            Some(SchemaError::TooLong {
                field: "v".into(),
                max: 3,
                actual: 4
            })
        );
    }
}
