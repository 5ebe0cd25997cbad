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
use softmesh_fusion::query::ReplyFormat;
use softmesh_schema::codec::{self, AnyMessage};
use softmesh_schema::{keys, Mesh};
use softmesh_transport::{
    now_ns, Query, QueryReply, QueryRequest, QueryResult, TransportError, ZenohTransport,
};
use tracing::debug;

/// Serves `softmesh/<site>/fused/**`, answered by `node` for the
/// configured `outputs`, until the returned server is dropped.
pub fn declare_state_queryable(
    zenoh: &ZenohTransport,
    mesh: &Mesh,
    node: Arc<Mutex<FusionNode>>,
    outputs: &[Answerable],
) -> Result<<ZenohTransport as Query>::Server, TransportError> {
    let selector = keys::fused_all(mesh).map_err(|e| TransportError::Key {
        transport: "zenoh",
        key: format!("{mesh}/fused/**"),
        detail: e.to_string(),
    })?;
    let keys: Vec<softmesh_schema::KeyExpr> = outputs.iter().map(|o| o.key.clone()).collect();
    zenoh.serve(&selector, move |request| answer(request, &node, &keys))
}

/// The replies to one query: one per configured output it asks for that
/// has data, or why there are none.
fn answer(
    request: &QueryRequest,
    node: &Mutex<FusionNode>,
    keys: &[softmesh_schema::KeyExpr],
) -> QueryResult {
    let matches =
        |key: &softmesh_schema::KeyExpr| keys.iter().any(|k| k == key) && request.asks_for(key);
    let answers = {
        let node = match node.lock() {
            Ok(node) => node,
            Err(poisoned) => poisoned.into_inner(),
        };
        node.handle_query(now_ns(), &request.parameters, matches)
    }
    .map_err(|e| e.to_string())?;
    if answers.is_empty() {
        return Err(format!("no fused output matches {}", request.key_expr));
    }
    let mut replies = Vec::new();
    let mut last_error = None;
    for answer in &answers {
        match reply(answer) {
            Ok(reply) => replies.push(reply),
            Err(e) => last_error = Some(e),
        }
    }
    debug!(key_expr = %request.key_expr, parameters = %request.parameters, answered = replies.len(), "state query");
    if replies.is_empty() {
        return Err(last_error.unwrap_or_else(|| "no data yet".to_owned()));
    }
    Ok(replies)
}

fn reply(answer: &StateAnswer) -> Result<QueryReply, String> {
    let (message, age_ns) = answer.found.as_ref().map_err(Clone::clone)?;
    let any = AnyMessage::from(message.clone());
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
    Ok(QueryReply {
        key: answer.key.as_str().to_owned(),
        payload,
        encoding: encoding.to_string(),
        age_ns: Some(*age_ns),
    })
}
