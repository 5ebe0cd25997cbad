//! `softmesh demo`: the whole mesh on the embedded default. The simulated
//! robot behind a real edge agent, the real fusion process and a viewer, in
//! one process, talking over the real transports (iceoryx2 shared memory
//! for raw samples, Zenoh on loopback for everything else); no router.
//!
//! Each run is its own mesh: unless `--site`, `--domain` or
//! `$SOFTMESH_DOMAIN` names one, it picks a fresh domain
//! (`demo-<pid>-<random>`), so demos running at once on one host never
//! exchange samples over shared memory, and prints it.

mod accuracy;
#[cfg(test)]
mod estimator_harness;
mod grasp_accuracy;
mod joint_accuracy;
mod joint_calibration;
mod score;
mod training;
mod view;

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use clap::Args;
use softmesh_edge::agent::{run_agent, SourceSet};
use softmesh_edge::config::{RawAgentConfig, RawSim};
use softmesh_fusion_service::RawServiceConfig;
use softmesh_schema::codec::decode_any;
use softmesh_schema::keys::{self, ParsedKey};
use softmesh_schema::mesh::{choose_domain, DOMAIN_ENV};
use softmesh_schema::{KeyExpr, Mesh};
use softmesh_transport::{Subscriber, Transport, ZenohSettings, ZenohTransport};

pub use accuracy::{Accuracy, ErrorSeries, Proportion};
pub use score::{run as run_score, score, Score, ScoreArgs};
use view::LiveView;

use crate::spinner::Spinner;

use crate::watch::interrupt_flag;
use crate::ToolError;

/// `softmesh demo`
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// How long the robot runs [s].
    #[arg(long, default_value_t = 30.0, value_name = "SECONDS")]
    pub duration: f64,
    /// Seed of the simulated robot (its build spread and noise).
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Simulated seconds of gripper grasps the shape classifier trains on
    /// (a different seed; as fast as possible, before the run).
    #[arg(long, default_value_t = 180.0, value_name = "SECONDS")]
    pub train: f64,
    /// Site segment of the keys [default: lab]. Given without --domain,
    /// the demo runs on that site without a domain (keys softmesh/<site>/...).
    #[arg(long)]
    pub site: Option<String>,
    /// Domain of the mesh [default: $SOFTMESH_DOMAIN, else a fresh one per
    /// run unless --site is given]: keys are softmesh.<domain>/<site>/...
    #[arg(long)]
    pub domain: Option<String>,
    /// Zenoh port on 127.0.0.1 the fusion process listens on (0: any free port).
    #[arg(long, default_value_t = 0)]
    pub port: u16,
    /// No live view: progress lines only (the default when stdout is not a terminal).
    #[arg(long)]
    pub no_live: bool,
    /// Print the final summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// The simulated scenario: `demo` (the two-joint arm with light loads and
    /// the gripper) or `paper` (the same robot under paper-like loads, about
    /// ±20 N and ±0.5 N·m).
    #[arg(long, default_value = "demo", value_name = "NAME")]
    pub scenario: String,
    /// Use this calibration file instead of calibrating the simulated robot
    /// first (e.g. one `softmesh calibrate` wrote).
    #[arg(long, value_name = "FILE.toml")]
    pub calibration: Option<std::path::PathBuf>,
    /// Simulated seconds of free motion (no load, gripper open) the joint
    /// calibration fits each actuator's stiffness on, before the run.
    #[arg(long, default_value_t = 20.0, value_name = "SECONDS")]
    pub calibration_run: f64,
}

fn failed(what: &str) -> impl Fn(String) -> ToolError + '_ {
    move |e| ToolError::Failed(format!("{what}: {e}"))
}

pub fn run(args: DemoArgs) -> Result<(), ToolError> {
    if !(args.duration.is_finite() && args.duration > 0.0) {
        return Err(ToolError::Usage(format!(
            "--duration must be positive, got {}",
            args.duration
        )));
    }
    let env = std::env::var(DOMAIN_ENV).ok();
    let mesh = demo_mesh(
        args.site.as_deref(),
        choose_domain(args.domain.as_deref(), None, env.as_deref()),
        fresh_domain,
    )?;
    let port = match args.port {
        0 => free_port()?,
        p => p,
    };
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let fused_all = keys::fused_all(&mesh).map_err(|e| ToolError::Failed(e.to_string()))?;
    eprintln!("softmesh demo: mesh {mesh}; Zenoh on {endpoint}");
    eprintln!("  watch it: softmesh watch '{fused_all}' --zenoh-connect {endpoint}");
    // The robot is built from `seed`; tare, training and the run each get
    // their own noise and object jitter.
    let calibration =
        match &args.calibration {
            Some(path) => {
                let text = std::fs::read_to_string(path).map_err(|e| ToolError::File {
                    path: path.clone(),
                    detail: e.to_string(),
                })?;
                let calibration = softmesh_fusion::calibration_file::parse_calibration(&text)
                    .map_err(|e| ToolError::File {
                        path: path.clone(),
                        detail: e.to_string(),
                    })?;
                eprintln!("softmesh demo: calibration from {}", path.display());
                calibration
            }
            None => calibrate_robot(&args)?,
        };
    eprintln!(
        "  training the shape classifier on {:.0} s of simulated grasps ...",
        args.train
    );
    let trained = {
        let _spinner = Spinner::start("training");
        training::train_classifier(args.seed, args.seed + 2, args.train, &calibration)?
    };
    let (lo, hi) = trained.cv_grasps.wilson95().unwrap_or((0.0, 1.0));
    eprintln!(
        "  {} labelled grasps ({} samples), k = {} (cross-validation grouped by grasp: \
         {}/{} grasps right, 95 % CI {:.1}–{:.1} %)",
        trained.grasps,
        trained.samples,
        trained.best_k,
        trained.cv_grasps.successes,
        trained.cv_grasps.trials,
        lo * 100.0,
        hi * 100.0
    );
    let stop = interrupt_flag();
    let fusion_stop = Arc::new(AtomicBool::new(false));
    let fusion = start_fusion(
        &mesh,
        &endpoint,
        trained.model,
        calibration,
        fusion_stop.clone(),
    )?;
    let viewer = ZenohTransport::open(&peer_of(&endpoint))?;
    let mut fused = viewer.subscriber(&fused_all)?;
    let mut truth = viewer
        .subscriber(&keys::truth_all(&mesh).map_err(|e| ToolError::Failed(e.to_string()))?)?;
    let edge = start_edge(&args, &mesh, &endpoint, fusion_stop.clone())?;
    eprintln!(
        "  edge agent (simulated robot, seed {}) and fusion process running; Zenoh on {endpoint}",
        args.seed
    );
    let live = !args.no_live && std::io::IsTerminal::is_terminal(&std::io::stdout());
    let mut view = LiveView::new(live, args.duration);
    let mut accuracy = Accuracy::default();
    let start = Instant::now();
    let end = start + Duration::from_secs_f64(args.duration);
    while Instant::now() < end && !stop.load(Ordering::Relaxed) && !edge.is_finished() {
        drain(&mut truth, &mut accuracy, &mut view, true)?;
        drain(&mut fused, &mut accuracy, &mut view, false)?;
        view.maybe_draw(start.elapsed(), &accuracy);
        std::thread::sleep(Duration::from_millis(5));
    }
    let interrupted = stop.load(Ordering::Relaxed);
    // Stops the edge agent (its shutdown watches this flag) and fusion.
    fusion_stop.store(true, Ordering::Relaxed);
    let edge_result = edge
        .join()
        .map_err(|_| ToolError::Failed("the edge agent panicked".into()))?;
    let _ = fusion.join();
    view.finish();
    if let Err(e) = edge_result {
        return Err(ToolError::Failed(format!("edge agent: {e}")));
    }
    let elapsed = start.elapsed().as_secs_f64().min(args.duration);
    view::print_summary(
        "softmesh demo",
        &accuracy,
        &mesh,
        elapsed,
        interrupted,
        args.json,
    );
    Ok(())
}

/// What a user does with a new robot before using it: tare the finger
/// sensors, then a short free-motion run fitted for each actuator's
/// stiffness (`softmesh calibrate`'s free-motion fit).
fn calibrate_robot(args: &DemoArgs) -> Result<softmesh_fusion::model::ModelCalibration, ToolError> {
    let calibration = {
        let _spinner = Spinner::start("taring the finger sensors");
        training::tare_calibration(args.seed, args.seed + 1)?
    };
    eprintln!(
        "softmesh demo: tared the finger sensors (R0 per segment at zero pressure; \
         resistance noise {:.2} mΩ) and fitted each segment's free-bending curve on \
         the gripper closing on nothing (free-bending model error {:.1} %)",
        calibration.finger.resistance_noise_ohm * 1e3,
        calibration.finger.free_bending_error * 100.0
    );
    let fits = {
        let _spinner = Spinner::start("calibrating the joints on simulated free motion");
        joint_calibration::calibrate_joints(
            &args.scenario,
            args.seed,
            args.seed + 4,
            args.calibration_run,
            &calibration,
        )?
    };
    eprintln!(
        "  calibrated each actuator's stiffness on {:.0} s of free motion:",
        args.calibration_run
    );
    for fit in &fits {
        let scales: Vec<String> = fit
            .scale
            .iter()
            .zip(&fit.scale_std)
            .map(|(s, sd)| format!("{:+.1} ± {:.1} %", (s - 1.0) * 100.0, sd * 100.0))
            .collect();
        eprintln!(
            "    {}: {} against the nominal k(Δl); {}",
            fit.device,
            scales.join(", "),
            fit.quality
        );
    }
    Ok(joint_calibration::with_joint_stiffness(calibration, &fits))
}

/// The demo's mesh: `site` (default `lab`) in `domain`; with neither
/// given, `lab` in a `fresh` domain, so that runs at once are apart.
fn demo_mesh(
    site: Option<&str>,
    domain: Option<&str>,
    fresh: impl FnOnce() -> String,
) -> Result<Mesh, ToolError> {
    let usage = |e: softmesh_schema::SchemaError| ToolError::Usage(e.to_string());
    match (site, domain) {
        (None, None) => Mesh::new(keys::DEFAULT_SITE, Some(&fresh())).map_err(usage),
        (site, domain) => Mesh::new(site.unwrap_or(keys::DEFAULT_SITE), domain).map_err(usage),
    }
}

/// `demo-<pid>-<4 random hex digits>`: unique among the processes of a
/// host (the pid), and unlike a dead run's that had the same pid.
fn fresh_domain() -> String {
    use std::hash::{BuildHasher, Hasher};
    let mut hasher = std::collections::hash_map::RandomState::new().build_hasher();
    hasher.write_u128(
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos()),
    );
    format!(
        "demo-{}-{:04x}",
        std::process::id(),
        hasher.finish() & 0xffff
    )
}

/// A peer that connects to the fusion process and listens on an ephemeral
/// loopback port, so Zenoh's gossip connects every peer of the demo to
/// every other (peers do not route for each other).
fn peer_of(endpoint: &str) -> ZenohSettings {
    ZenohSettings::loopback(vec![], vec![endpoint.to_owned()])
}

fn free_port() -> Result<u16, ToolError> {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .map_err(|e| ToolError::Failed(format!("no free loopback port: {e}")))
}

/// Feeds every waiting message of one subscription into the accuracy and view.
fn drain(
    subscriber: &mut impl Subscriber,
    accuracy: &mut Accuracy,
    view: &mut LiveView,
    is_truth: bool,
) -> Result<(), ToolError> {
    for _ in 0..10_000 {
        let Some(envelope) = subscriber.try_recv()? else {
            return Ok(());
        };
        let Ok(message) = decode_any(&envelope.payload) else {
            view.undecodable += 1;
            continue;
        };
        let (device, kind) = match KeyExpr::parse(&envelope.key) {
            Ok(ParsedKey::Fused { device, kind, .. }) => (device, kind),
            Ok(ParsedKey::Truth { device, what, .. }) => match what.parse() {
                Ok(kind) => (device, kind),
                Err(_) => continue,
            },
            _ => continue,
        };
        if is_truth {
            accuracy.add_truth(&device, kind, message.clone());
        } else {
            accuracy.add_estimate(&device, kind, &message);
        }
        view.record(&device, kind, is_truth, message);
    }
    Ok(())
}

fn start_fusion(
    mesh: &Mesh,
    endpoint: &str,
    classifier: softmesh_fusion::classify::ShapeClassifier,
    calibration: softmesh_fusion::model::ModelCalibration,
    stop: Arc<AtomicBool>,
) -> Result<std::thread::JoinHandle<()>, ToolError> {
    let site = mesh.site();
    let domain = mesh
        .domain()
        .map(|d| format!("domain = \"{d}\"\n"))
        .unwrap_or_default();
    let text = format!(
        r#"
node = "fusion"
ingest = "auto"
[zenoh]
listen = ["{endpoint}"]
[engine]
site = "{site}"
{domain}[[engine.joints]]
device = "j1"
[[engine.joints]]
device = "j2"
[[engine.chains]]
device = "arm"
joints = ["j1", "j2"]
[[engine.grippers]]
device = "gripper"
"#
    );
    let raw = RawServiceConfig::from_toml_str(&text, Path::new("demo"))
        .map_err(|e| failed("fusion config")(e.to_string()))?;
    let mut config = raw
        .resolve(Path::new("."))
        .map_err(|e| failed("fusion config")(e.to_string()))?;
    config.classifier = Some(classifier);
    config.calibration = calibration;
    std::thread::Builder::new()
        .name("fusion".into())
        .spawn(move || {
            if let Err(e) = softmesh_fusion_service::run(config, stop) {
                eprintln!("softmesh demo: fusion process failed: {e}");
            }
        })
        .map_err(|e| failed("fusion thread")(e.to_string()))
}

type EdgeHandle = std::thread::JoinHandle<Result<(), String>>;

fn start_edge(
    args: &DemoArgs,
    mesh: &Mesh,
    endpoint: &str,
    stop: Arc<AtomicBool>,
) -> Result<EdgeHandle, ToolError> {
    let raw = RawAgentConfig {
        site: Some(mesh.site().to_string()),
        domain: mesh.domain().map(ToString::to_string),
        node: Some("edge-sim".into()),
        zenoh: peer_of(endpoint),
        sim: Some(RawSim {
            preset: Some(args.scenario.clone()),
            seed: Some(args.seed),
            run_seed: Some(args.seed + 3),
            duration_s: Some(args.duration + 1.0),
            realtime: Some(true),
            scenario_file: None,
        }),
        ..RawAgentConfig::default()
    };
    let options = raw
        .options()
        .map_err(|e| failed("edge config")(e.to_string()))?;
    let sources: SourceSet = raw
        .sources(Path::new("."))
        .map_err(|e| failed("edge sources")(e.to_string()))?;
    let duration = Duration::from_secs_f64(args.duration);
    std::thread::Builder::new()
        .name("edge".into())
        .spawn(move || {
            let runtime = tokio::runtime::Builder::new_multi_thread()
                .worker_threads(1)
                .enable_all()
                .build()
                .map_err(|e| e.to_string())?;
            let deadline = Instant::now() + duration;
            let shutdown = async move {
                while Instant::now() < deadline && !stop.load(Ordering::Relaxed) {
                    tokio::time::sleep(Duration::from_millis(50)).await;
                }
            };
            runtime
                .block_on(async move { run_agent(options, sources, shutdown).await })
                .map(|_| ())
                .map_err(|e| e.to_string())
        })
        .map_err(|e| failed("edge thread")(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn with_no_site_or_domain_given_each_run_gets_a_fresh_domain_on_lab() {
        let mesh = demo_mesh(None, None, || "fresh-1".into()).unwrap();
        assert_eq!(mesh, Mesh::new("lab", Some("fresh-1")).unwrap());
        let (a, b) = (fresh_domain(), fresh_domain());
        assert_ne!(a, b, "two runs' domains differ");
        assert!(
            a.starts_with(&format!("demo-{}-", std::process::id())),
            "{a}"
        );
        assert!(Mesh::new("lab", Some(&a)).is_ok(), "{a} is a valid domain");
    }

    #[test]
    fn a_given_site_or_domain_is_used_as_told() {
        let never = || -> String { panic!("no fresh domain when told") };
        assert_eq!(
            demo_mesh(Some("bench"), None, never).unwrap(),
            Mesh::new("bench", None).unwrap()
        );
        assert_eq!(
            demo_mesh(None, Some("7"), never).unwrap(),
            Mesh::new("lab", Some("7")).unwrap()
        );
        assert_eq!(
            demo_mesh(Some("s"), Some("7"), never).unwrap(),
            Mesh::new("s", Some("7")).unwrap()
        );
        assert!(matches!(
            demo_mesh(Some("a/b"), None, never),
            Err(ToolError::Usage(_))
        ));
    }
}
