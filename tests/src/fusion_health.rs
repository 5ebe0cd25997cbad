//! Reading a fusion process's health reports in end-to-end tests: waiting
//! until every sample an agent published is in, and checking that each
//! sample received ended in exactly one place.

use std::time::Duration;

use softmesh_schema::{codec, Health};
use softmesh_transport::Subscriber;

use crate::eventually;

/// The samples `report` counts on the streams `names` (good and bad).
pub fn streams_total(report: &Health, names: &[&str]) -> u64 {
    names
        .iter()
        .filter_map(|n| report.stream(n))
        .map(|s| s.good + s.bad)
        .sum()
}

/// Payloads the fusion process received over either transport.
pub fn received(report: &Health) -> u64 {
    streams_total(report, &["ingest.zenoh", "ingest.iceoryx2"])
}

/// The first health report that has received at least `published`
/// samples and counts the same as the report before it: copies from a
/// route switch make `received` pass `published` before the last sample,
/// so one report alone does not say that nothing is still on its way.
/// Panics, with the last report, if none does within 60 s.
pub fn once_settled(health: &mut impl Subscriber, published: u64) -> Health {
    once_counted(health, published, received)
}

/// The first health report whose `counted` (what a test accounts a
/// published sample by: received, lost, ...) reaches `published` and
/// equals the report before it. Panics, with the last report, if none
/// does within 60 s.
pub fn once_counted(
    health: &mut impl Subscriber,
    published: u64,
    counted: impl Fn(&Health) -> u64,
) -> Health {
    let mut last = None;
    let mut previous = None;
    eventually(Duration::from_secs(60), || {
        let e = health.recv_timeout(Duration::from_millis(200)).unwrap()?;
        let report: Health = codec::decode(&e.payload).unwrap();
        let now = counted(&report);
        last = Some(report.clone());
        let settled = previous.replace(now) == Some(now);
        (now >= published && settled).then_some(report)
    })
    .unwrap_or_else(|| panic!("{published} published, never all counted: {last:#?}"))
}

/// That every sample `report` received ended once: accepted or refused on
/// one of `streams` (`in.<device>/<sensor>`), or dropped for a named reason
/// before reaching one.
pub fn assert_each_sample_ends_once(report: &Health, streams: &[&str]) {
    let dropped = streams_total(
        report,
        &[
            "ingest.undecodable",
            "drop.unknown_stream",
            "drop.other_route",
            "drop.not_ours",
        ],
    );
    assert_eq!(
        streams_total(report, streams) + dropped,
        received(report),
        "each sample received ends once: on its stream, or a named drop: {report:#?}"
    );
}

/// Samples accepted on `streams`.
pub fn accepted(report: &Health, streams: &[&str]) -> u64 {
    streams
        .iter()
        .filter_map(|n| report.stream(n))
        .map(|s| s.good)
        .sum()
}
