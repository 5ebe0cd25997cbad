//! `softmesh watch`, `softmesh query` and `softmesh router`: the mesh seen
//! from any host reachable over Zenoh.

use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use clap::Args;
use softmesh_schema::codec::{self, AnyMessage};
use softmesh_transport::{Query, Subscriber, Transport, ZenohSettings, ZenohTransport};

use crate::mesh_args::MeshArgs;
use crate::render::describe;
use crate::ToolError;

/// `softmesh watch`
#[derive(Debug, Args)]
pub struct WatchArgs {
    /// Key expression, e.g. 'softmesh/lab/fused/**' or softmesh/lab/raw/j1/a1.
    pub key_expr: String,
    /// Print each message as one line of JSON: {"key", "age_ns", "message"}
    /// (age: receive time minus the message stamp; message: the schema's
    /// JSON form).
    #[arg(long)]
    pub json: bool,
    /// Stop after this many messages.
    #[arg(long, value_name = "N")]
    pub count: Option<u64>,
    /// Stop after this many seconds.
    #[arg(long, value_name = "SECONDS")]
    pub duration: Option<f64>,
    #[command(flatten)]
    pub mesh: MeshArgs,
}

/// `softmesh query`
#[derive(Debug, Args)]
pub struct QueryArgs {
    /// Key expression of fused state, e.g. softmesh/lab/fused/j1/pose or 'softmesh/lab/fused/**'.
    pub key_expr: String,
    /// The time asked for: ns or s since the Unix epoch, or negative seconds
    /// before now (-0.5). Default: the latest state.
    #[arg(long, value_name = "TIME", allow_hyphen_values = true)]
    pub at: Option<String>,
    /// Print each reply as one line of JSON: {"key", "age_ns", "message"}
    /// (age: as the fusion process reports it).
    #[arg(long)]
    pub json: bool,
    /// How long to wait for replies [s].
    #[arg(long, default_value_t = 2.0, value_name = "SECONDS")]
    pub timeout: f64,
    #[command(flatten)]
    pub mesh: MeshArgs,
}

/// `softmesh router`
#[derive(Debug, Args)]
pub struct RouterArgs {
    /// Zenoh JSON5 config (deploy/router.json5); default: listen on tcp/0.0.0.0:7447.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Listen endpoint (repeatable), overriding the config's.
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Stop after this many seconds (default: until Ctrl-C).
    #[arg(long, value_name = "SECONDS")]
    pub duration: Option<f64>,
}

fn key_arg(text: &str) -> Result<softmesh_schema::KeyExpr, ToolError> {
    softmesh_schema::KeyExpr::from_user(text)
        .map_err(|e| ToolError::Usage(format!("bad key expression {text:?}: {e}")))
}

/// A flag set by Ctrl-C.
pub fn interrupt_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let set = flag.clone();
    // A second handler (tests, embedding) is not an error worth failing for.
    let _ = ctrlc::set_handler(move || set.store(true, Ordering::Relaxed));
    flag
}

/// Renders one payload as a line of text.
fn render(payload: &[u8]) -> String {
    match codec::decode_any(payload) {
        Ok(message) => format!("{:<16} {}", kind_name(&message), describe(&message)),
        // Text replies (a calibration's JSON or TOML) are shown as they are.
        Err(_) if !payload.is_empty() && std::str::from_utf8(payload).is_ok() => {
            String::from_utf8_lossy(payload).into_owned()
        }
        Err(e) => format!("(undecodable, {} bytes: {e})", payload.len()),
    }
}

/// One payload as one JSON object: `{"key", "age_ns", "message"}`, with the
/// message in its JSON form; a payload that is not a softmesh message gives
/// `"message": null` and an `"error"` saying why. `age_ns` is how old the
/// data was when it was received (`null` when unknown).
pub fn json_line(key: &str, age_ns: Option<u64>, payload: &[u8]) -> String {
    let message = codec::decode_any(payload).and_then(|m| m.to_json());
    let mut line = serde_json::Map::new();
    line.insert("key".into(), key.into());
    line.insert("age_ns".into(), age_ns.into());
    match message.map(|json| serde_json::from_str::<serde_json::Value>(&json)) {
        Ok(Ok(message)) => {
            line.insert("message".into(), message);
        }
        Ok(Err(e)) => {
            line.insert("message".into(), serde_json::Value::Null);
            line.insert("error".into(), e.to_string().into());
        }
        Err(e) => {
            line.insert("message".into(), serde_json::Value::Null);
            line.insert(
                "error".into(),
                format!("undecodable, {} bytes: {e}", payload.len()).into(),
            );
        }
    }
    serde_json::Value::Object(line).to_string()
}

/// How old a payload's data is at `now_ns`: now minus its stamp (0 for a
/// stamp ahead of this host's clock); `None` for a payload that does not
/// decode.
fn age_at(payload: &[u8], now_ns: u64) -> Option<u64> {
    codec::decode_any(payload)
        .ok()
        .map(|m| now_ns.saturating_sub(m.stamp().timestamp_ns))
}

fn kind_name(message: &AnyMessage) -> &'static str {
    message.kind().schema_name().trim_start_matches("softmesh.")
}

pub fn run_watch(args: WatchArgs) -> Result<(), ToolError> {
    let key = key_arg(&args.key_expr)?;
    let zenoh = args.mesh.open()?;
    let mut subscriber = zenoh.subscriber(&key)?;
    let stop = interrupt_flag();
    let deadline = args
        .duration
        .map(|s| Instant::now() + Duration::from_secs_f64(s.max(0.0)));
    let mut seen = 0u64;
    let mut out = std::io::stdout().lock();
    eprintln!("watching {key} (Ctrl-C to stop)");
    while !stop.load(Ordering::Relaxed) {
        if deadline.is_some_and(|d| Instant::now() >= d) || args.count.is_some_and(|n| seen >= n) {
            break;
        }
        if let Some(envelope) = subscriber.recv_timeout(Duration::from_millis(100))? {
            seen += 1;
            if args.json {
                let age_ns = age_at(&envelope.payload, softmesh_transport::now_ns());
                writeln!(
                    out,
                    "{}",
                    json_line(&envelope.key, age_ns, &envelope.payload)
                )?;
            } else {
                writeln!(out, "{}  {}", envelope.key, render(&envelope.payload))?;
            }
        }
    }
    eprintln!("{seen} messages");
    Ok(())
}

pub fn run_query(args: QueryArgs) -> Result<(), ToolError> {
    let key = key_arg(&args.key_expr)?;
    let zenoh = args.mesh.open()?;
    let (parameters, selector) = match &args.at {
        Some(at) => (format!("at={at}"), format!("{key}?at={at}")),
        None => (String::new(), key.to_string()),
    };
    let timeout = Duration::from_secs_f64(args.timeout.max(0.01));
    let replies = zenoh.get(&key, &parameters, timeout)?;
    let answered = replies.answers.len();
    let mut out = std::io::stdout().lock();
    for reply in &replies.answers {
        if args.json {
            writeln!(
                out,
                "{}",
                json_line(&reply.key, reply.age_ns, &reply.payload)
            )?;
        } else {
            let age = reply
                .age_ns
                .map_or_else(String::new, |age_ns| format!("age_ns={age_ns}"));
            writeln!(out, "{}  {}  ({age})", reply.key, render(&reply.payload))?;
        }
    }
    let errors = replies.errors;
    if answered == 0 {
        // Every error once, in the one message the failure prints.
        let why = if errors.is_empty() {
            "no reply: is softmesh-fusion running and reachable with these --zenoh-* options?"
                .to_owned()
        } else {
            errors.join("; ")
        };
        return Err(ToolError::Failed(format!("{selector}: {why}")));
    }
    for e in &errors {
        eprintln!("softmesh: {e}");
    }
    Ok(())
}

pub fn run_router(args: RouterArgs) -> Result<(), ToolError> {
    let listen = if args.listen.is_empty() && args.config.is_none() {
        vec!["tcp/0.0.0.0:7447".to_owned()]
    } else {
        args.listen.clone()
    };
    let settings = ZenohSettings {
        mode: softmesh_transport::ZenohMode::Router,
        listen,
        config_file: args.config.clone(),
        ..ZenohSettings::default()
    };
    let router = ZenohTransport::open(&settings)?;
    let endpoints = if settings.listen.is_empty() {
        "the endpoints of its config file".to_owned()
    } else {
        settings.listen.join(", ")
    };
    eprintln!("zenoh router {} listening on {endpoints}", router.id());
    if args.config.is_none() {
        eprintln!(
            "warning: plain TCP, no authentication, no access control: anyone who reaches \
             this port may publish and serve anything (for a secured site see README, \
             \"Security\": softmesh secure init)"
        );
    }
    let stop = interrupt_flag();
    let deadline = args
        .duration
        .map(|s| Instant::now() + Duration::from_secs_f64(s.max(0.0)));
    while !stop.load(Ordering::Relaxed) && deadline.is_none_or(|d| Instant::now() < d) {
        std::thread::sleep(Duration::from_millis(100));
    }
    Ok(())
}
