//! The state queryable: any Zenoh client on any host, in any language, asks
//! `softmesh/<site>/fused/<device>/<kind>` (wildcards allowed) for the
//! latest state, or `?at=<time>` for the state at a past time, and gets the
//! codec's bytes — or its JSON form with `?format=json`. Each reply carries
//! an attachment `age_ns=<n>`: how old the data behind it is. Times are on
//! the samples' time base (the wall clock for live hardware, the log's for a
//! replay), and "now" is mapped onto it.

use std::sync::atomic::{AtomicI64, Ordering};
use std::sync::{Arc, Mutex};

use softmesh_fusion::engine::FusionEngine;
use softmesh_fusion::output::FusedMessage;
use softmesh_fusion::query::{parse_state_query, ReplyFormat, StateQuery};
use softmesh_schema::codec::{self, AnyMessage};
use softmesh_schema::{keys, FusedKind, KeyExpr};
use softmesh_transport::now_ns;
use tracing::debug;
use zenoh::query::{Query, Queryable};
use zenoh::Wait;

/// A fused output the process can answer for.
#[derive(Debug, Clone)]
pub struct Answerable {
    pub device: String,
    pub kind: FusedKind,
    pub key: KeyExpr,
}

/// Declares the queryable on `softmesh/<site>/fused/**`.
pub fn declare_state_queryable(
    session: &zenoh::Session,
    site: &str,
    engine: Arc<Mutex<FusionEngine>>,
    outputs: Vec<Answerable>,
    clock_offset_ns: Arc<AtomicI64>,
) -> zenoh::Result<Queryable<()>> {
    let selector = keys::fused_all(site).map_err(|e| e.to_string())?;
    session
        .declare_queryable(selector.as_str().to_owned())
        .complete(true)
        .callback(move |query| {
            // "Now" on the samples' time base (a replayed log's, for instance).
            let offset = clock_offset_ns.load(Ordering::Relaxed);
            let now = (i128::from(now_ns()) - i128::from(offset)).max(0) as u64;
            answer(&query, &engine, &outputs, now)
        })
        .wait()
}

fn answer(query: &Query, engine: &Mutex<FusionEngine>, outputs: &[Answerable], now: u64) {
    let request = match parse_state_query(query.parameters().as_str(), now) {
        Ok(request) => request,
        Err(e) => return reply_error(query, &e.to_string()),
    };
    let matching: Vec<&Answerable> = outputs
        .iter()
        .filter(|o| {
            zenoh::key_expr::KeyExpr::try_from(o.key.as_str())
                .map(|k| query.key_expr().intersects(&k))
                .unwrap_or(false)
        })
        .collect();
    if matching.is_empty() {
        return reply_error(
            query,
            &format!("no fused output matches {}", query.key_expr()),
        );
    }
    let mut answered = 0;
    let mut last_error = None;
    for output in matching {
        let found = {
            let engine = match engine.lock() {
                Ok(engine) => engine,
                Err(poisoned) => poisoned.into_inner(),
            };
            lookup(&engine, output, &request, now)
        };
        match found.and_then(|(message, age)| reply(query, output, &message, age, request.format)) {
            Ok(()) => answered += 1,
            Err(e) => last_error = Some(e),
        }
    }
    if answered == 0 {
        let reason = last_error.unwrap_or_else(|| "no data yet".to_owned());
        reply_error(query, &reason);
    }
    debug!(selector = %query.selector(), answered, "state query");
}

fn lookup(
    engine: &FusionEngine,
    output: &Answerable,
    request: &StateQuery,
    now: u64,
) -> Result<(FusedMessage, u64), String> {
    match request.at_ns {
        None => engine
            .latest(&output.device, output.kind)
            .map(|m| {
                let age = now.saturating_sub(m.stamp().timestamp_ns);
                (m, age)
            })
            .ok_or_else(|| format!("{}: no data yet", output.key)),
        Some(t) => engine
            .at(&output.device, output.kind, t)
            .map_err(|e| format!("{}: {e}", output.key)),
    }
}

/// The schema message inside a fused message.
pub fn to_any(message: &FusedMessage) -> AnyMessage {
    into_any(message.clone())
}

/// The schema message inside a fused message, moved out.
pub fn into_any(message: FusedMessage) -> AnyMessage {
    match message {
        FusedMessage::Pose(m) => m.into(),
        FusedMessage::Wrench(m) => m.into(),
        FusedMessage::Shape(m) => m.into(),
        FusedMessage::Contact(m) => m.into(),
        FusedMessage::Grasp(m) => m.into(),
        FusedMessage::Chain(m) => m.into(),
    }
}

fn reply(
    query: &Query,
    output: &Answerable,
    message: &FusedMessage,
    age_ns: u64,
    format: ReplyFormat,
) -> Result<(), String> {
    let any = to_any(message);
    let (payload, encoding) = match format {
        ReplyFormat::Postcard => (
            any.encode().map_err(|e| e.to_string())?,
            codec::encoding_name_of(any.kind()),
        ),
        ReplyFormat::Json => (
            any.to_json().map_err(|e| e.to_string())?.into_bytes(),
            codec::json_encoding_name_of(any.kind()),
        ),
    };
    query
        .reply(output.key.as_str().to_owned(), payload)
        .encoding(encoding)
        .attachment(format!("age_ns={age_ns}"))
        .wait()
        .map_err(|e| e.to_string())
}

fn reply_error(query: &Query, message: &str) {
    if let Err(e) = query.reply_err(message.to_owned()).wait() {
        debug!(error = %e, "could not send query error");
    }
}
