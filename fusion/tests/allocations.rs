//! Allocations per joint update in steady state, counted by a global
//! allocator: a fusion node fed bus cycles of nine joints (and, apart,
//! one sample per payload) must make, record, hand out and encode every
//! fused pose and wrench without touching the heap once warmed up.
//!
//! Decoding a payload allocates (the schema codec builds owned names and
//! vectors); those allocations are counted apart, by decoding the same
//! bytes on their own, and left out of the figure. Counts are
//! deterministic, so they are asserted; times are not measured here.
//!
//! Run with `--nocapture` to see the figures.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use softmesh_fusion::encoded::EncodedBatch;
use softmesh_fusion::model::ModelCalibration;
use softmesh_fusion::node::{Arrival, FusionNode, Via};
use softmesh_fusion::FusionEngine;
use softmesh_schema::codec::{self, WireMessage};
use softmesh_schema::{
    keys, ActuatorCycle, ActuatorSample, BusCycle, CycleEntry, DeviceCycle, Mesh, SampleStatus,
    SourceId, Stamp,
};

/// Counts the allocations made on the thread that asked for counting
/// (tests run on threads of their own, in parallel).
struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
    /// Encoded bytes handed out on this thread (for the figures).
    static WIRE_BYTES: Cell<u64> = const { Cell::new(0) };
    static WIRE_MESSAGES: Cell<u64> = const { Cell::new(0) };
}

fn note_allocation() {
    // `try_with`: the allocator may run while the thread is torn down.
    let counted = COUNTING.try_with(|on| on.replace(false)).unwrap_or(false);
    if !counted {
        return;
    }
    let n = ALLOCATIONS.with(|n| {
        n.set(n.get() + 1);
        n.get()
    });
    // `ALLOCATION_TRACES=k`: where the first k counted allocations of each
    // run come from (counting is off while the trace is taken).
    let traces = std::env::var("ALLOCATION_TRACES")
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
        .unwrap_or(0);
    if n <= traces {
        eprintln!(
            "allocation {n}:\n{}",
            std::backtrace::Backtrace::force_capture()
        );
    }
    COUNTING.with(|on| on.set(true));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note_allocation();
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Allocations (and reallocations) `f` makes on this thread.
fn allocations_of<T>(f: impl FnOnce() -> T) -> (T, u64) {
    ALLOCATIONS.with(|n| n.set(0));
    COUNTING.with(|on| on.set(true));
    let out = f();
    COUNTING.with(|on| on.set(false));
    (out, ALLOCATIONS.with(Cell::get))
}

const JOINTS: usize = 9;
const ACTUATORS: usize = 4;
const PERIOD_NS: u64 = 10_000_000;
const T0_NS: u64 = 1_800_000_000_000_000_000;
/// Cycles before counting: longer than the history window (`history_s`
/// below), so every ring, queue and pool has reached its size.
const WARM_UP_CYCLES: u64 = 300;
const COUNTED_CYCLES: u64 = 200;
/// Chords and pressures of a joint at rest, bent a little.
const CHORDS_M: [f32; ACTUATORS] = [0.100, 0.102, 0.104, 0.102];
const PRESSURES_PA: [f32; ACTUATORS] = [20_000.0, 21_000.0, 22_000.0, 21_000.0];

fn node(site: &str) -> FusionNode {
    let mut config = format!("site = \"{site}\"\nhistory_s = 1.0\n");
    for j in 1..=JOINTS {
        config.push_str(&format!("[[joints]]\ndevice = \"j{j}\"\n"));
    }
    let calibration = ModelCalibration::default();
    let resolved = softmesh_fusion::engine_config::parse_engine_config(&config, &calibration)
        .expect("the test config resolves");
    let engine = FusionEngine::new(resolved, calibration).expect("the engine builds");
    FusionNode::new(engine).expect("the node builds")
}

fn sample(joint: usize, actuator: usize, cycle: u64) -> ActuatorSample {
    let source = SourceId::new(&format!("ospj-{joint}-{actuator}")).unwrap();
    ActuatorSample {
        stamp: Stamp::new(source, T0_NS + cycle * PERIOD_NS, cycle + 1),
        pressure_pa: PRESSURES_PA[actuator],
        range_m: CHORDS_M[actuator],
        status: SampleStatus::VALID,
    }
}

fn bus_cycle(cycle: u64) -> BusCycle {
    BusCycle {
        devices: (1..=JOINTS)
            .map(|j| DeviceCycle {
                device: format!("j{j}"),
                cycle: ActuatorCycle {
                    samples: (0..ACTUATORS)
                        .map(|a| CycleEntry {
                            sensor: format!("a{}", a + 1),
                            sample: sample(j, a, cycle),
                        })
                        .collect(),
                },
            })
            .collect(),
    }
}

/// What one run counted.
#[derive(Debug, Default)]
struct Counted {
    /// Allocations of the node's work and the encoding of what it handed
    /// out, decoding left out.
    allocations: u64,
    /// Allocations of decoding the same payloads alone.
    decoding: u64,
    /// Fused messages handed out.
    transmits: u64,
}

/// One payload into the node, everything it hands out encoded into
/// `batch` (reused), as the fusion service does.
fn step(
    node: &mut FusionNode,
    key: &str,
    payload: &[u8],
    received_ns: u64,
    batch: &mut EncodedBatch,
) -> u64 {
    node.handle_timeout(received_ns);
    node.handle_payload(Arrival {
        key,
        payload,
        received_ns,
        via: Via::Zenoh,
    })
    .expect("the payload is ingested");
    batch.clear();
    node.drain_encoded(batch);
    for (entry, bytes) in batch.iter() {
        // What a transport would take: the key and the bytes.
        assert!(!entry.key.as_str().is_empty() && !bytes.is_empty());
        WIRE_BYTES.with(|n| n.set(n.get() + bytes.len() as u64));
        WIRE_MESSAGES.with(|n| n.set(n.get() + 1));
    }
    batch.len() as u64
}

fn decode_alone<M: WireMessage>(payload: &[u8]) -> u64 {
    allocations_of(|| drop(codec::decode::<M>(payload).expect("decodes"))).1
}

/// Runs `cycles` bus cycles; counts the last `COUNTED_CYCLES`.
fn run_bus_cycles(site: &str) -> Counted {
    let mut node = node(site);
    let mesh = Mesh::new(site, None).unwrap();
    let key = keys::bus_cycle(&mesh, "bus0").unwrap();
    let mut batch = EncodedBatch::new();
    let mut counted = Counted::default();
    for cycle in 0..WARM_UP_CYCLES + COUNTED_CYCLES {
        let payload = codec::encode(&bus_cycle(cycle)).unwrap();
        let received_ns = T0_NS + cycle * PERIOD_NS + 1_000_000;
        if cycle < WARM_UP_CYCLES {
            step(&mut node, key.as_str(), &payload, received_ns, &mut batch);
            continue;
        }
        let (handed, n) =
            allocations_of(|| step(&mut node, key.as_str(), &payload, received_ns, &mut batch));
        counted.allocations += n;
        counted.decoding += decode_alone::<BusCycle>(&payload);
        counted.transmits += handed;
    }
    counted.allocations -= counted.decoding.min(counted.allocations);
    counted
}

/// Runs one sample per payload; counts the last `COUNTED_CYCLES` cycles.
fn run_samples(site: &str) -> Counted {
    let mut node = node(site);
    let mesh = Mesh::new(site, None).unwrap();
    let keys: Vec<Vec<String>> = (1..=JOINTS)
        .map(|j| {
            (1..=ACTUATORS)
                .map(|a| {
                    keys::raw(&mesh, format!("j{j}"), format!("a{a}"))
                        .unwrap()
                        .as_str()
                        .to_owned()
                })
                .collect()
        })
        .collect();
    let mut batch = EncodedBatch::new();
    let mut counted = Counted::default();
    for cycle in 0..WARM_UP_CYCLES + COUNTED_CYCLES {
        let received_ns = T0_NS + cycle * PERIOD_NS + 1_000_000;
        for (j, joint_keys) in keys.iter().enumerate() {
            for (a, key) in joint_keys.iter().enumerate() {
                let payload = codec::encode(&sample(j + 1, a, cycle)).unwrap();
                if cycle < WARM_UP_CYCLES {
                    step(&mut node, key, &payload, received_ns, &mut batch);
                    continue;
                }
                let (handed, n) =
                    allocations_of(|| step(&mut node, key, &payload, received_ns, &mut batch));
                counted.allocations += n;
                counted.decoding += decode_alone::<ActuatorSample>(&payload);
                counted.transmits += handed;
            }
        }
    }
    counted.allocations -= counted.decoding.min(counted.allocations);
    counted
}

fn report(what: &str, counted: &Counted) -> f64 {
    let updates = COUNTED_CYCLES * JOINTS as u64;
    let per_update = counted.allocations as f64 / updates as f64;
    println!(
        "{what}: {updates} joint updates, {} fused messages handed out ({:.1} B each encoded): \
         {} allocations ({per_update:.2} per joint update) beside decoding's {} ({:.2} per joint update)",
        counted.transmits,
        WIRE_BYTES.with(Cell::get) as f64 / WIRE_MESSAGES.with(Cell::get).max(1) as f64,
        counted.allocations,
        counted.decoding,
        counted.decoding as f64 / updates as f64,
    );
    per_update
}

#[test]
fn a_joint_update_from_a_bus_cycle_allocates_nothing_in_steady_state() {
    let counted = run_bus_cycles("allocbus");
    report("bus cycles", &counted);
    // A pose and a wrench per joint per cycle.
    assert_eq!(counted.transmits, 2 * COUNTED_CYCLES * JOINTS as u64);
    assert_eq!(counted.allocations, 0, "{counted:?}");
}

#[test]
fn a_joint_update_from_single_samples_allocates_nothing_in_steady_state() {
    let counted = run_samples("allocsamples");
    report("single samples", &counted);
    assert_eq!(counted.transmits, 2 * COUNTED_CYCLES * JOINTS as u64);
    assert_eq!(counted.allocations, 0, "{counted:?}");
}

#[test]
fn the_counter_sees_an_allocation() {
    // The figures above mean something only if allocations are seen.
    let (v, n) = allocations_of(|| vec![1u8; 3]);
    assert_eq!(v.len(), 3);
    assert_eq!(n, 1);
}
