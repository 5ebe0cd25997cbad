//! The state queryable: any Zenoh client on any host, in any language, asks
//! `softmesh/<site>/fused/<device>/<kind>` (wildcards allowed) for the
//! latest state, or `?at=<time>` for the state at a past time, and gets the
//! codec's bytes — or its JSON form with `?format=json`. Each reply carries
//! an attachment `age_ns=<n>`: how old the data behind it is. Times are on
//! the time base of the source behind each device (the wall clock for live
//! hardware, the log's for a replay), and "now" is mapped onto it
//! ([`FusionNode::handle_query`]).

use std::sync::{Arc, Mutex};

use softmesh_fusion::node::{Answerable, FusionNode, StateAnswer};
use softmesh_fusion::output::FusedMessage;
use softmesh_fusion::query::ReplyFormat;
use softmesh_schema::codec::{self, AnyMessage};
use softmesh_schema::{keys, Mesh};
use softmesh_transport::now_ns;
use tracing::debug;
use zenoh::query::{Query, Queryable};
use zenoh::Wait;

/// Declares the queryable on `softmesh/<site>/fused/**`, answered by `node`
/// for the configured `outputs`.
pub fn declare_state_queryable(
    session: &zenoh::Session,
    mesh: &Mesh,
    node: Arc<Mutex<FusionNode>>,
    outputs: &[Answerable],
) -> zenoh::Result<Queryable<()>> {
    let selector = keys::fused_all(mesh).map_err(|e| e.to_string())?;
    // Each output's key as Zenoh sees it, matched against queries.
    let zenoh_keys: Vec<(String, zenoh::key_expr::KeyExpr<'static>)> = outputs
        .iter()
        .filter_map(|o| {
            let key = zenoh::key_expr::KeyExpr::try_from(o.key.as_str().to_owned()).ok()?;
            Some((o.key.as_str().to_owned(), key))
        })
        .collect();
    session
        .declare_queryable(selector.as_str().to_owned())
        .complete(true)
        .callback(move |query| answer(&query, &node, &zenoh_keys))
        .wait()
}

fn answer(
    query: &Query,
    node: &Mutex<FusionNode>,
    zenoh_keys: &[(String, zenoh::key_expr::KeyExpr<'static>)],
) {
    let matches = |key: &softmesh_schema::KeyExpr| {
        zenoh_keys
            .iter()
            .any(|(k, z)| k == key.as_str() && query.key_expr().intersects(z))
    };
    let answers = {
        let node = match node.lock() {
            Ok(node) => node,
            Err(poisoned) => poisoned.into_inner(),
        };
        node.handle_query(now_ns(), query.parameters().as_str(), matches)
    };
    let answers = match answers {
        Ok(answers) if answers.is_empty() => {
            return reply_error(
                query,
                &format!("no fused output matches {}", query.key_expr()),
            )
        }
        Ok(answers) => answers,
        Err(e) => return reply_error(query, &e.to_string()),
    };
    let mut answered = 0;
    let mut last_error = None;
    for answer in &answers {
        match reply(query, answer) {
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

fn reply(query: &Query, answer: &StateAnswer) -> Result<(), String> {
    let (message, age_ns) = answer.found.as_ref().map_err(Clone::clone)?;
    let any = to_any(message);
    let (payload, encoding) = match answer.format {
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
        .reply(answer.key.as_str().to_owned(), payload)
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
