//! Command-line definition of `softmesh`.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

/// softmesh: a sensor mesh for soft robots.
///
/// Edge agents publish raw pressure, range and resistance samples; the fusion
/// process turns them into joint pose and wrench, finger shape, contact and
/// grasp state. This command evaluates the models offline and works with a
/// running mesh.
#[derive(Debug, Parser)]
#[command(name = "softmesh", version, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Evaluate the finger and joint models offline (SI in, JSON out).
    ///
    /// For people calibrating hardware and for scripts: every input is in SI
    /// units (m, Pa relative to ambient), every output is one JSON object on
    /// stdout. Bad input exits with code 2 and a message on stderr.
    #[command(subcommand)]
    Model(ModelCommand),
    /// Run the whole mesh on a simulated robot and report its accuracy.
    ///
    /// In one command, with no hardware and no router: the simulated robot
    /// (a two-joint manipulator and a two-finger gripper grasping circles,
    /// squares and triangles), the edge agent and the fusion process, over
    /// the real transports. Shows a live view, then an accuracy summary
    /// measured against the simulator's ground truth. Ctrl-C ends it early.
    Demo(crate::demo::DemoArgs),
    /// Print every message published on a key expression, as it arrives.
    ///
    /// Example: softmesh watch 'softmesh/lab/fused/**' --zenoh-connect tcp/127.0.0.1:7447
    Watch(crate::watch::WatchArgs),
    /// Serve the fused state live to Foxglove (WebSocket protocol).
    ///
    /// The 3D panel shows joint plates, the chain, finger centrelines
    /// coloured by contact, the grasped object and joint wrenches; every
    /// fused key is also a plain JSON channel for plots. In Foxglove: Open
    /// connection, Foxglove WebSocket, ws://127.0.0.1:8765; then import the
    /// layout deploy/foxglove-layout.json.
    ///
    /// Example: softmesh view --zenoh-connect tcp/127.0.0.1:7447
    View(crate::foxglove::ViewArgs),
    /// Ask the fusion process for the latest state, or the state at a time.
    ///
    /// Example: softmesh query softmesh/lab/fused/j1/pose --at -0.5 --json
    Query(crate::watch::QueryArgs),
    /// Record the mesh to an MCAP file (Foxglove opens it, 3D panel included).
    Record(crate::record::RecordArgs),
    /// Play an MCAP recording back onto the mesh.
    Replay(crate::record::ReplayArgs),
    /// Rewrite a recording cut off mid-write into a whole MCAP file.
    ///
    /// Every schema, channel and message before the cut, as recorded, then
    /// a fresh summary and footer: any MCAP reader (Foxglove, Python's
    /// seeking reader) opens the result.
    ///
    /// Example: softmesh recover cut.mcap -o ok.mcap
    Recover(crate::record::RecoverArgs),
    /// Re-fuse a recording's raw samples (e.g. with a new calibration) into a new recording.
    ///
    /// As fast as possible and deterministic: time comes from the recorded
    /// receive times, so the same input gives a byte-identical output.
    ///
    /// Example: softmesh refuse run.mcap --calibration new.toml -o run-new.mcap
    Refuse(crate::refuse::RefuseArgs),
    /// Score a recording's fused messages against its simulator truth (the demo's figures).
    ///
    /// Example: softmesh score run-new.mcap --json
    Score(crate::demo::ScoreArgs),
    /// Fit calibration from recordings and write a calibration file.
    Calibrate(crate::calibrate::CalibrateArgs),
    /// Train or evaluate the KNN shape classifier.
    #[command(subcommand)]
    Classify(crate::classify::ClassifyCommand),
    /// Statistics of labelled feature vectors.
    #[command(subcommand)]
    Stats(crate::stats::StatsCommand),
    /// Export what a recording holds in other forms (features as CSV, ROS 2 bags).
    #[command(subcommand)]
    Export(crate::export::ExportCommand),
    /// Draw PNG pictures: finger centrelines, joint and chain pose, time series.
    #[command(subcommand)]
    Plot(crate::plot::PlotCommand),
    /// Run a Zenoh router (what zenohd is) for a multi-host site.
    ///
    /// Example: softmesh router --config deploy/router.json5
    Router(crate::watch::RouterArgs),
    /// Measure the mesh: latency, throughput and cost, beside the bare transport.
    ///
    /// Runs the real softmesh-fusion and softmesh-edge binaries (they must
    /// sit beside this one: cargo build --release --bins) over iceoryx2
    /// (receivers waiting for events, then spinning), Zenoh peer to peer and
    /// a Zenoh router on loopback, and prints every figure with its target.
    /// About seven minutes with the defaults on a 2-core machine.
    ///
    /// Example: target/release/softmesh bench --json > bench.json
    Bench(crate::bench::BenchArgs),
    /// Secure a site: CA, node certificates, and configs with TLS and roles.
    ///
    /// Example: softmesh secure init --site lab --out site/ --node edge:robot-can --node fusion:brain
    #[command(subcommand)]
    Secure(crate::secure::SecureCommand),
    /// The bare transport's relay that `softmesh bench` starts.
    #[command(hide = true)]
    BenchRelay(crate::bench::relay::RelayArgs),
    /// The fusion node over synthetic samples, which `softmesh bench` counts the instructions of.
    #[command(hide = true)]
    BenchCostKernel(crate::bench::cost::KernelArgs),
}

/// `softmesh model ...`
#[derive(Debug, Subcommand)]
pub enum ModelCommand {
    /// Joint pose (and wrench) from actuator arc lengths or laser chords.
    ///
    /// Example: softmesh model joint --lengths 0.055,0.05,0.045,0.05
    /// prints length_m, curvature_per_m, bend_rad, direction_rad, position_m,
    /// rotation (row-major 3x3) and arc_lengths_m; with --pressures also
    /// wrench {force_z_n, torque_x_nm, torque_y_nm}.
    Joint(JointArgs),
    /// Actuator arc lengths that put the joint's top plate at a position.
    ///
    /// Example: softmesh model ik --position -0.0043,0,0.04975
    Ik(IkArgs),
    /// Finger shape, curvature per segment and contact from pressure and
    /// normalised segment resistances.
    ///
    /// Example: softmesh model finger --pressure 20000 --resistance-ratios 1.05,1.02,1.05
    Finger(FingerArgs),
}

/// Options shared by the model subcommands.
#[derive(Debug, Args)]
pub struct ConfigArg {
    /// Calibration file (TOML, see deploy/calibration.toml); every key is
    /// optional and defaults to MODELS.md's values.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
}

/// `softmesh model joint`
#[derive(Debug, Args)]
pub struct JointArgs {
    /// Actuator lengths in metres, one per actuator (n >= 3), in actuator
    /// order (actuator i sits at angle 360°·(i-1)/n from +x).
    #[arg(
        long,
        value_name = "L1,L2,...",
        value_delimiter = ',',
        required = true,
        allow_hyphen_values = true
    )]
    pub lengths: Vec<f64>,
    /// The lengths are laser chords (range + offset), not arc lengths.
    #[arg(long)]
    pub chords: bool,
    /// Actuator relative pressures in Pa, one per actuator; adds the wrench.
    #[arg(
        long,
        value_name = "P1,P2,...",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    pub pressures: Option<Vec<f64>>,
    /// Diameter d_s of the actuator circle in metres [default: √2·0.041].
    #[arg(long, value_name = "D")]
    pub ds: Option<f64>,
    #[command(flatten)]
    pub config: ConfigArg,
}

/// `softmesh model ik`
#[derive(Debug, Args)]
pub struct IkArgs {
    /// Top-plate centre in metres, in the joint base frame (z along the axis).
    #[arg(
        long,
        value_name = "X,Y,Z",
        value_delimiter = ',',
        num_args = 1,
        required = true,
        allow_hyphen_values = true
    )]
    pub position: Vec<f64>,
    /// Diameter d_s of the actuator circle in metres [default: √2·0.041].
    #[arg(long, value_name = "D")]
    pub ds: Option<f64>,
    /// Number of actuators [default: from the config, else 4].
    #[arg(long, value_name = "N")]
    pub actuators: Option<usize>,
    #[command(flatten)]
    pub config: ConfigArg,
}

/// `softmesh model finger`
#[derive(Debug, Args)]
pub struct FingerArgs {
    /// Finger chamber pressure in Pa, relative to ambient.
    #[arg(long, value_name = "P", allow_hyphen_values = true)]
    pub pressure: f64,
    /// Normalised segment resistances R̂ = (R − R_lead)/R0, base to tip, one
    /// per configured segment (default 3). Without them only the pressure
    /// branch is evaluated and the resistance fields are null.
    #[arg(
        long,
        value_name = "R1,R2,...",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    pub resistance_ratios: Option<Vec<f64>>,
    #[command(flatten)]
    pub config: ConfigArg,
}
