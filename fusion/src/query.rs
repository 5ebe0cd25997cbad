//! What a query on the fused state asks for, parsed from the Zenoh
//! selector's parameters (`softmesh/lab/fused/j1/pose?format=json;at=-0.5`).
//!
//! Pure parsing: the caller supplies "now".

/// Reply encoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ReplyFormat {
    /// The schema codec's bytes (default).
    #[default]
    Postcard,
    /// The schema's JSON form.
    Json,
}

/// One parsed query.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StateQuery {
    pub format: ReplyFormat,
    /// The time asked for (ns since the Unix epoch); `None` = latest.
    pub at_ns: Option<u64>,
}

/// A query parameter that could not be understood.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum QueryError {
    #[error("unknown format {0:?}: use format=json or format=postcard")]
    Format(String),
    #[error("unknown format {0:?}: a calibration is served as format=json or format=toml")]
    CalibrationFormat(String),
    #[error(
        "cannot read at={0:?}: give nanoseconds since the Unix epoch (at=1734100000000000000), \
         seconds since the epoch (at=1734100000.25) or seconds before now (at=-0.5)"
    )]
    Time(String),
    #[error("unknown query parameter {0:?}: the fused state understands format and at")]
    Unknown(String),
}

/// The form a calibration query asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CalibrationFormat {
    /// `{"device", "calibration", "fitted_from", "toml", "file"}` (default).
    #[default]
    Json,
    /// The calibration file's TOML text.
    Toml,
}

/// One parsed query of `softmesh/<site>/calibration/<device>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CalibrationQuery {
    pub format: CalibrationFormat,
    /// The time asked for (ns since the Unix epoch); `None` = now.
    pub at_ns: Option<u64>,
}

/// Parses a calibration query's parameters: `format=json|toml` and `at`
/// (read as for the fused state).
pub fn parse_calibration_query(
    parameters: &str,
    now_ns: u64,
) -> Result<CalibrationQuery, QueryError> {
    let mut query = CalibrationQuery::default();
    for pair in parameters.split([';', '&']).filter(|p| !p.is_empty()) {
        let (key, value) = pair.split_once('=').unwrap_or((pair, ""));
        match key {
            "format" => {
                query.format = match value {
                    "json" | "" => CalibrationFormat::Json,
                    "toml" => CalibrationFormat::Toml,
                    other => return Err(QueryError::CalibrationFormat(other.to_owned())),
                }
            }
            "at" => query.at_ns = Some(parse_time(value, now_ns)?),
            _ => return Err(QueryError::Unknown(key.to_owned())),
        }
    }
    Ok(query)
}

/// Parses selector parameters (`key=value` pairs separated by `;` or `&`).
pub fn parse_state_query(parameters: &str, now_ns: u64) -> Result<StateQuery, QueryError> {
    let mut query = StateQuery::default();
    for pair in parameters.split([';', '&']).filter(|p| !p.is_empty()) {
        let (key, value) = pair.split_once('=').unwrap_or((pair, ""));
        match key {
            "format" => query.format = parse_format(value)?,
            "at" => query.at_ns = Some(parse_time(value, now_ns)?),
            _ => return Err(QueryError::Unknown(key.to_owned())),
        }
    }
    Ok(query)
}

fn parse_format(value: &str) -> Result<ReplyFormat, QueryError> {
    match value {
        "json" => Ok(ReplyFormat::Json),
        "postcard" | "" => Ok(ReplyFormat::Postcard),
        other => Err(QueryError::Format(other.to_owned())),
    }
}

/// Seconds since the epoch are told from nanoseconds by size: anything
/// below 1e12 is seconds (year 33658 in seconds, 1970 + 16 min in ns).
fn parse_time(value: &str, now_ns: u64) -> Result<u64, QueryError> {
    let bad = || QueryError::Time(value.to_owned());
    if let Ok(ns) = value.parse::<u64>() {
        return Ok(if ns < 1_000_000_000_000 {
            ns.saturating_mul(1_000_000_000)
        } else {
            ns
        });
    }
    let seconds: f64 = value.parse().map_err(|_| bad())?;
    if !seconds.is_finite() {
        return Err(bad());
    }
    if seconds < 0.0 {
        // `as u64` saturates, and `now_ns as f64` may round above now_ns:
        // the subtraction saturates too, so no `at` can wrap past zero.
        let ago = (-seconds * 1e9) as u64;
        Ok(now_ns.saturating_sub(ago))
    } else if seconds < 1e12 {
        Ok((seconds * 1e9) as u64)
    } else {
        Err(bad())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NOW: u64 = 1_734_100_000_000_000_000;

    #[test]
    fn empty_parameters_ask_for_the_latest_postcard() {
        assert_eq!(parse_state_query("", NOW).unwrap(), StateQuery::default());
    }

    #[test]
    fn format_json_and_relative_time_are_understood() {
        let q = parse_state_query("format=json;at=-0.5", NOW).unwrap();
        assert_eq!(q.format, ReplyFormat::Json);
        assert_eq!(q.at_ns, Some(NOW - 500_000_000));
        let q = parse_state_query("at=-0.5&format=json", NOW).unwrap();
        assert_eq!(q.at_ns, Some(NOW - 500_000_000));
    }

    #[test]
    fn absolute_times_in_ns_and_seconds_agree() {
        let ns = parse_state_query("at=1734099999250000000", NOW).unwrap();
        let s = parse_state_query("at=1734099999.25", NOW).unwrap();
        assert_eq!(ns.at_ns, Some(1_734_099_999_250_000_000));
        assert!(s.at_ns.unwrap().abs_diff(ns.at_ns.unwrap()) < 1_000);
    }

    #[test]
    fn bad_parameters_are_errors_that_say_what_is_understood() {
        for bad in [
            "format=xml",
            "at=yesterday",
            "at=NaN",
            "at=inf",
            "colour=red",
        ] {
            let err = parse_state_query(bad, NOW).unwrap_err();
            assert!(!err.to_string().is_empty(), "{bad}");
        }
        assert!(matches!(
            parse_state_query("colour=red", NOW),
            Err(QueryError::Unknown(_))
        ));
    }

    #[test]
    fn relative_time_before_the_epoch_saturates() {
        assert_eq!(parse_state_query("at=-1e30", 5).unwrap().at_ns, Some(0));
        // A "now" that f64 rounds up (NOW is a multiple of 2^14; f64 holds
        // steps of 256 there) and the farthest finite pasts: the epoch,
        // never a wrap to a time centuries ahead.
        for far in ["at=-1e308", "at=-1.7976931348623157e308", "at=-1e10"] {
            assert_eq!(
                parse_state_query(far, NOW + 255).unwrap().at_ns,
                Some(0),
                "{far}"
            );
        }
    }
}
