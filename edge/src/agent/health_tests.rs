//! Tests of [`HealthTracker`]: faults named by the stream they came from.

use softmesh_codec::can::mapping::CanMapping;
use softmesh_codec::can::protocol::{encode_board_frame, BoardFrame};
use softmesh_codec::can::CanDecoder;
use softmesh_codec::serial::{BoardLineDecoder, BoardProfile};
use softmesh_codec::source::{FaultOrigin, SourceEvent};
use softmesh_schema::{SourceId, Validate};

use super::*;

const S: u64 = 1_000_000_000;

fn record_all(tracker: &mut HealthTracker, events: &[SourceEvent]) {
    for event in events {
        match event {
            SourceEvent::Fault(fault) => tracker.record_fault(fault),
            SourceEvent::Resistance { device, sensor, .. } => {
                tracker.record_sample(&format!("{device}/{sensor}"));
            }
            _ => {}
        }
    }
}

fn bad(health: &Health, name: &str) -> Option<u64> {
    health.stream(name).map(|s| s.bad)
}

fn fault(stream: &str, origin: FaultOrigin, kind: FaultKind) -> Fault {
    Fault {
        stream: stream.to_owned(),
        origin,
        kind,
        line: None,
        detail: String::new(),
    }
}

#[test]
fn a_saturated_channel_of_one_finger_is_named_by_that_finger_in_health() {
    let mut decoder = BoardLineDecoder::new(
        BoardProfile::gripper(),
        SourceId::new("serial-ttyACM0").unwrap(),
        "/dev/ttyACM0",
    );
    // a2 of finger_a sits at the ADC's top rail (1023 counts): saturated.
    let mut events = Vec::new();
    let text = "t_ms,a1,a2,a3,b1,b2,b3,pressure\n\
                0,500,500,500,500,500,500,1\n\
                10,500,1023,500,500,500,500,1\n\
                20,500,1023,500,500,500,500,1\n\
                30,500,500,500,500,500,500,1\n";
    decoder.feed(text.as_bytes(), 5 * S, &mut events);

    let mut tracker = HealthTracker::new("edge-gripper", 0);
    record_all(&mut tracker, &events);
    let health = tracker.snapshot(S);
    health.validate().unwrap();
    assert_eq!(
        bad(&health, "fault.gripper/finger_a.invalid_value"),
        Some(2),
        "{health:#?}"
    );
    assert_eq!(bad(&health, "fault.gripper/finger_b.invalid_value"), None);
    assert_eq!(bad(&health, "fault.invalid_value"), Some(2));
    assert_eq!(
        tracker.faults_from("gripper/finger_a", FaultKind::InvalidValue),
        2
    );
    assert_eq!(health.stream("gripper/finger_b").map(|s| s.good), Some(2));
}

#[test]
fn a_bad_shared_pressure_names_every_finger_and_a_bad_line_names_the_port() {
    let mut decoder = BoardLineDecoder::new(
        BoardProfile::gripper(),
        SourceId::new("serial-ttyACM0").unwrap(),
        "/dev/ttyACM0",
    );
    let mut events = Vec::new();
    let text = "t_ms,a1,a2,a3,b1,b2,b3,pressure\n0,500,500,500,500,500,500,abc\n1,2\n";
    decoder.feed(text.as_bytes(), 5 * S, &mut events);
    let mut tracker = HealthTracker::new("edge", 0);
    record_all(&mut tracker, &events);
    let health = tracker.snapshot(S);
    assert_eq!(
        bad(&health, "fault.gripper/finger_a.invalid_value"),
        Some(1)
    );
    assert_eq!(
        bad(&health, "fault.gripper/finger_b.invalid_value"),
        Some(1)
    );
    assert_eq!(
        bad(&health, "fault.invalid_value"),
        Some(1),
        "one fault, two streams"
    );
    assert_eq!(bad(&health, "fault./dev/ttyACM0.column_count"), Some(1));
}

#[test]
fn can_faults_name_the_mapped_stream_or_the_bus_and_board() {
    let mut decoder = CanDecoder::new("can0", CanMapping::joint("j1", &[1, 2]).unwrap());
    let frame = |node, seq| {
        encode_board_frame(&BoardFrame {
            node,
            pressure_kpa: 20.0,
            range_mm: 40.0,
            seq,
            status: 0,
        })
    };
    let mut events = Vec::new();
    for f in [frame(2, 5), frame(2, 5), frame(3, 0)] {
        decoder.decode(&f, None, &mut events);
    }
    let mut tracker = HealthTracker::new("edge-j1", 0);
    record_all(&mut tracker, &events);
    let health = tracker.snapshot(S);
    assert_eq!(
        bad(&health, "fault.j1/a2.invalid_value"),
        Some(1),
        "{health:#?}"
    );
    assert_eq!(bad(&health, "fault.can0/node3.unknown_frame_id"), Some(1));
    assert_eq!(bad(&health, "fault.unknown_frame_id"), Some(1));
}

#[test]
fn origins_beyond_the_cap_are_counted_as_other_streams() {
    let mut tracker = HealthTracker::new("edge", 0);
    let extra = 5;
    for i in 0..MAX_FAULT_ORIGINS + extra {
        let origin = FaultOrigin::Sensors(vec![("j1".into(), format!("a{i}"))]);
        tracker.record_fault(&fault("can0", origin, FaultKind::SequenceGap));
    }
    let health = tracker.snapshot(S);
    health.validate().unwrap();
    assert_eq!(bad(&health, OTHER_STREAMS), Some(extra as u64));
    assert_eq!(
        bad(&health, "fault.sequence_gap"),
        Some((MAX_FAULT_ORIGINS + extra) as u64)
    );
    let per_origin = health
        .streams
        .iter()
        .filter(|s| s.name.starts_with("fault.j1/"))
        .count();
    assert_eq!(per_origin, MAX_FAULT_ORIGINS);
}

#[test]
fn entries_that_do_not_fit_the_message_are_counted_as_other_streams() {
    let mut tracker = HealthTracker::new("edge", 0);
    let kinds = FaultKind::ALL;
    let mut total = 0;
    for i in 0..MAX_FAULT_ORIGINS {
        for kind in kinds {
            let origin = FaultOrigin::Board(format!("node{i}"));
            tracker.record_fault(&fault("can0", origin, kind));
            total += 1;
        }
    }
    let health = tracker.snapshot(S);
    health.validate().unwrap();
    assert_eq!(health.streams.len(), softmesh_schema::health::MAX_STREAMS);
    let listed: u64 = health
        .streams
        .iter()
        .filter(|s| s.name.starts_with("fault.can0/"))
        .map(|s| s.bad)
        .sum();
    assert_eq!(listed + bad(&health, OTHER_STREAMS).unwrap(), total);
    for kind in kinds {
        assert_eq!(
            bad(&health, &format!("fault.{}", kind.as_str())),
            Some(MAX_FAULT_ORIGINS as u64)
        );
    }
}

#[test]
fn a_long_port_name_keeps_its_end_within_the_schema_limit() {
    let mut tracker = HealthTracker::new("edge", 0);
    let port = "/dev/serial/by-id/usb-Arduino__www.arduino.cc__0043_75833353035351F0A1B2-if00";
    tracker.record_fault(&fault(port, FaultOrigin::Stream, FaultKind::Disconnected));
    let health = tracker.snapshot(S);
    health.validate().unwrap();
    let entry = health
        .streams
        .iter()
        .find(|s| s.name.ends_with(".disconnected") && s.name != "fault.disconnected")
        .expect("a per-origin entry");
    assert!(entry.name.len() <= softmesh_schema::health::MAX_NAME_LEN);
    assert!(entry.name.starts_with("fault.~"), "{}", entry.name);
    assert!(entry.name.contains("F0A1B2-if00"), "{}", entry.name);
}

#[test]
fn publisher_failures_are_reported_first_and_only_when_there_are_some() {
    let mut tracker = HealthTracker::new("edge", 0);
    tracker.record_sample("j1/a1");
    let quiet = tracker.snapshot(1_000_000_000);
    assert!(
        quiet.streams.iter().all(|s| !s.name.contains('.')),
        "{quiet:?}"
    );
    tracker.record_mesh(MeshStats {
        shm_declare_failures: 2,
        shm_skipped: 5,
        ..MeshStats::default()
    });
    let report = tracker.snapshot(2_000_000_000);
    let names: Vec<&str> = report.streams.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(
        names,
        ["declare_failed.iceoryx2", "skipped.iceoryx2", "j1/a1"]
    );
    assert_eq!(report.stream("skipped.iceoryx2").map(|s| s.bad), Some(5));
    assert_eq!(
        report.stream("declare_failed.iceoryx2").map(|s| s.bad),
        Some(2)
    );
}

#[test]
fn keys_a_second_mesh_was_seen_on_are_a_health_line_only_when_seen() {
    let mut tracker = HealthTracker::new("edge", 0);
    tracker.record_sample("j1/a1");
    assert_eq!(bad(&tracker.snapshot(S), "shm.other_mesh"), None);
    tracker.record_other_mesh(3);
    let health = tracker.snapshot(2 * S);
    assert_eq!(bad(&health, "shm.other_mesh"), Some(3));
    assert!(health.validate().is_ok());
}

#[test]
fn each_streams_last_sequence_handed_to_the_transport_is_reported() {
    let mut tracker = HealthTracker::new("edge", 0);
    tracker.record_sample("j1/a1");
    tracker.record_sequence("j1/a1", 41);
    tracker.record_sample("j1/a1");
    tracker.record_sequence("j1/a1", 42);
    tracker.record_unpublished("j1/a2");
    tracker.record_sequence("j1/a2", 7);
    let health = tracker.snapshot(S);
    let good = |name: &str| health.stream(name).map(|s| s.good);
    assert_eq!(good("last_sequence.j1/a1"), Some(42));
    assert_eq!(good("last_sequence.j1/a2"), Some(7), "published or not");
    assert_eq!(good("j1/a1"), Some(2), "the sample counts are unchanged");
    assert!(health.validate().is_ok());
}
