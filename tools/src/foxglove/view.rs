//! `softmesh view`: the fused state of a mesh, live in Foxglove.
//!
//! Subscribes to every fused key of the site (as `softmesh watch` does) and
//! serves the Foxglove WebSocket protocol: the 3D channels
//! ([`super::TRANSFORMS_TOPIC`], [`super::SCENE_TOPIC`]) and one plain JSON
//! channel per fused key for plots.

use std::collections::HashMap;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

use clap::Args;
use foxglove::schemas::{FrameTransforms, SceneUpdate};
use foxglove::{Channel, Context, RawChannel, WebSocketServer};
use softmesh_schema::codec::decode_any;
use softmesh_schema::keys::{self, ParsedKey};
use softmesh_schema::KeyExpr;
use softmesh_transport::{Subscriber, Transport};

use super::scene::{SceneBuilder, DEFAULT_CHAIN, DEFAULT_FINGER_SPACING_M};
use super::{plain_json, SCENE_TOPIC, TRANSFORMS_TOPIC};
use crate::mesh_args::MeshArgs;
use crate::watch::interrupt_flag;
use crate::ToolError;

/// `softmesh view`
#[derive(Debug, Args)]
pub struct ViewArgs {
    /// Address the Foxglove WebSocket server listens on.
    #[arg(long, default_value = "127.0.0.1", value_name = "ADDRESS")]
    pub host: String,
    /// Port of the Foxglove WebSocket server (0: any free port; the one
    /// taken is printed).
    #[arg(long, default_value_t = 8765, value_name = "PORT")]
    pub port: u16,
    /// Distance between the gripper's finger bases, for the 3D picture [m].
    #[arg(long, default_value_t = DEFAULT_FINGER_SPACING_M, value_name = "METRES")]
    pub finger_spacing: f64,
    /// A chain and its joints, base to tip (repeatable), as in the fusion
    /// config's `[[engine.chains]]`: the joints' wrenches are drawn on the
    /// chain's plates [default: arm=j1,j2, the demo robot].
    #[arg(long, value_name = "CHAIN=J1,J2,...")]
    pub chain: Vec<String>,
    /// Stop after this many seconds [default: until Ctrl-C].
    #[arg(long, value_name = "SECONDS")]
    pub duration: Option<f64>,
    #[command(flatten)]
    pub mesh: MeshArgs,
}

/// The scene builder `args` describe.
fn scene_builder(args: &ViewArgs) -> Result<SceneBuilder, ToolError> {
    if !(args.finger_spacing.is_finite() && args.finger_spacing > 0.0) {
        return Err(ToolError::Usage(format!(
            "--finger-spacing must be a positive length in metres, not {}",
            args.finger_spacing
        )));
    }
    if args.chain.is_empty() {
        let (chain, joints) = DEFAULT_CHAIN;
        return Ok(SceneBuilder::new(args.finger_spacing).with_chain(chain, &joints));
    }
    let mut builder = SceneBuilder::new(args.finger_spacing);
    for text in &args.chain {
        let parsed = text
            .split_once('=')
            .map(|(chain, joints)| (chain, joints.split(',').collect::<Vec<_>>()))
            .filter(|(chain, joints)| !chain.is_empty() && joints.iter().all(|j| !j.is_empty()));
        let Some((chain, joints)) = parsed else {
            return Err(ToolError::Usage(format!(
                "--chain {text:?}: expected CHAIN=JOINT,JOINT,... (e.g. arm=j1,j2)"
            )));
        };
        builder = builder.with_chain(chain, &joints);
    }
    Ok(builder)
}

/// The server's channels: the two 3D ones and a plain one per key.
struct Channels {
    context: Arc<Context>,
    transforms: Channel<FrameTransforms>,
    scene: Channel<SceneUpdate>,
    plain: HashMap<String, Arc<RawChannel>>,
}

impl Channels {
    fn new(context: Arc<Context>) -> Self {
        Self {
            transforms: context
                .channel_builder(TRANSFORMS_TOPIC)
                .build::<FrameTransforms>(),
            scene: context.channel_builder(SCENE_TOPIC).build::<SceneUpdate>(),
            plain: HashMap::new(),
            context,
        }
    }

    fn plain(&mut self, key: &str) -> Result<&Arc<RawChannel>, ToolError> {
        if !self.plain.contains_key(key) {
            let channel = self
                .context
                .channel_builder(key)
                .message_encoding("json")
                .build_raw()
                .map_err(|e| ToolError::Failed(format!("foxglove channel {key}: {e}")))?;
            self.plain.insert(key.to_owned(), channel);
        }
        Ok(&self.plain[key])
    }
}

/// Serves the fused state to Foxglove until Ctrl-C or `--duration`.
pub fn run_view(args: ViewArgs) -> Result<(), ToolError> {
    let mut scene = scene_builder(&args)?;
    let mesh = args.mesh.mesh()?;
    let key = keys::fused_all(&mesh).map_err(|e| ToolError::Usage(format!("bad mesh: {e}")))?;
    let zenoh = args.mesh.open()?;
    let mut subscriber = zenoh.subscriber(&key)?;
    let context = Context::new();
    let server = WebSocketServer::new()
        .name("softmesh")
        .bind(args.host.clone(), args.port)
        .context(&context)
        .start_blocking()
        .map_err(|e| {
            ToolError::Failed(format!(
                "cannot serve Foxglove on {}:{}: {e}",
                args.host, args.port
            ))
        })?;
    eprintln!(
        "foxglove server on ws://{}:{} serving {key} (Ctrl-C to stop)",
        args.host,
        server.port()
    );
    let mut channels = Channels::new(context);
    let mut undecodable = 0u64;
    let stop = interrupt_flag();
    let deadline = args
        .duration
        .map(|s| Instant::now() + Duration::from_secs_f64(s.max(0.0)));
    let mut served = 0u64;
    while !stop.load(Ordering::Relaxed) && deadline.is_none_or(|d| Instant::now() < d) {
        let Some(envelope) = subscriber.recv_timeout(Duration::from_millis(100))? else {
            continue;
        };
        let (Ok(message), Ok(ParsedKey::Fused { device, .. })) =
            (decode_any(&envelope.payload), KeyExpr::parse(&envelope.key))
        else {
            note_skipped(
                &mut undecodable,
                &envelope.key,
                "not a fused softmesh message",
            );
            continue;
        };
        let json = match plain_json(&message) {
            Ok(json) => json,
            Err(e) => {
                note_skipped(&mut undecodable, &envelope.key, e);
                continue;
            }
        };
        let time_ns = message.stamp().timestamp_ns;
        let update = scene.update(&device, &message);
        if let Some(transforms) = &update.transforms {
            channels.transforms.log_with_time(transforms, time_ns);
        }
        if let Some(update) = &update.scene {
            channels.scene.log_with_time(update, time_ns);
        }
        channels.plain(&envelope.key)?.log_with_meta(
            json.as_bytes(),
            foxglove::PartialMetadata::with_log_time(time_ns),
        );
        served += 1;
    }
    server.stop().wait_blocking();
    eprintln!("{served} messages served, {undecodable} skipped");
    Ok(())
}

/// Counts a skipped payload; says why for the first one only.
fn note_skipped(count: &mut u64, key: &str, why: impl std::fmt::Display) {
    if *count == 0 {
        eprintln!("softmesh: {key}: {why}; skipped (later ones are only counted)");
    }
    *count += 1;
}
