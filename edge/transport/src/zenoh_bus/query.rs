//! [`Query`] over Zenoh: a server is a queryable, `get` a Zenoh query. A
//! reply's age travels as the attachment `age_ns=<n>`, the form non-Rust
//! clients read.

use std::time::Duration;

use softmesh_schema::KeyExpr;
use tracing::debug;
use zenoh::query::Query as ZenohQuery;
use zenoh::sample::Sample;
use zenoh::Wait;

use super::{declare_err, ZenohTransport, NAME};
use crate::{Query, QueryReply, QueryRequest, QueryResult, Replies, TransportError};

/// The attachment prefix carrying [`QueryReply::age_ns`].
const AGE_PREFIX: &str = "age_ns=";

/// A declared Zenoh queryable; dropping it stops serving.
pub struct ZenohQueryServer {
    _queryable: zenoh::query::Queryable<()>,
}

impl Query for ZenohTransport {
    type Server = ZenohQueryServer;

    /// The queryable is declared complete: it answers for every key under
    /// `keys`.
    fn serve(
        &self,
        keys: &KeyExpr,
        handler: impl Fn(&QueryRequest) -> QueryResult + Send + Sync + 'static,
    ) -> Result<ZenohQueryServer, TransportError> {
        let queryable = self
            .session
            .declare_queryable(keys.as_str().to_owned())
            .complete(true)
            .callback(move |query| answer(&query, &handler))
            .wait()
            .map_err(|e| declare_err("queryable", keys, e))?;
        Ok(ZenohQueryServer {
            _queryable: queryable,
        })
    }

    fn get(
        &self,
        keys: &KeyExpr,
        parameters: &str,
        timeout: Duration,
    ) -> Result<Replies, TransportError> {
        let selector = if parameters.is_empty() {
            keys.as_str().to_owned()
        } else {
            format!("{keys}?{parameters}")
        };
        let replies = self
            .session
            .get(selector.clone())
            .timeout(timeout)
            .wait()
            .map_err(|e| TransportError::Query {
                transport: NAME,
                selector,
                detail: e.to_string(),
            })?;
        let mut got = Replies::default();
        while let Ok(reply) = replies.recv() {
            match reply.into_result() {
                Ok(sample) => got.answers.push(query_reply(&sample)),
                Err(e) => got
                    .errors
                    .push(String::from_utf8_lossy(&e.payload().to_bytes()).into_owned()),
            }
        }
        Ok(got)
    }
}

/// Runs the handler on one query and sends what it returns. When every
/// answer fails to send, the asker gets the last failure as an error.
fn answer(query: &ZenohQuery, handler: &impl Fn(&QueryRequest) -> QueryResult) {
    let request = QueryRequest {
        key_expr: query.key_expr().as_str().to_owned(),
        parameters: query.parameters().as_str().to_owned(),
    };
    let answers = match handler(&request) {
        Ok(answers) => answers,
        Err(reason) => return reply_error(query, &reason),
    };
    let mut sent = 0;
    let mut last_error = None;
    for reply in answers {
        match send(query, reply) {
            Ok(()) => sent += 1,
            Err(e) => last_error = Some(e),
        }
    }
    if let Some(reason) = last_error.filter(|_| sent == 0) {
        reply_error(query, &reason);
    }
    debug!(selector = %query.selector(), sent, "query answered");
}

fn send(query: &ZenohQuery, reply: QueryReply) -> Result<(), String> {
    let builder = query
        .reply(reply.key, reply.payload)
        .encoding(reply.encoding);
    let builder = match reply.age_ns {
        Some(age_ns) => builder.attachment(format!("{AGE_PREFIX}{age_ns}")),
        None => builder,
    };
    builder.wait().map_err(|e| e.to_string())
}

fn reply_error(query: &ZenohQuery, reason: &str) {
    if let Err(e) = query.reply_err(reason.to_owned()).wait() {
        debug!(error = %e, "could not send a query error");
    }
}

/// A received sample as a reply; an attachment that is not `age_ns=<n>`
/// leaves the age unknown.
fn query_reply(sample: &Sample) -> QueryReply {
    let age_ns = sample.attachment().and_then(|a| {
        let text = String::from_utf8_lossy(&a.to_bytes()).into_owned();
        text.strip_prefix(AGE_PREFIX)?.parse().ok()
    });
    QueryReply {
        key: sample.key_expr().as_str().to_owned(),
        payload: sample.payload().to_bytes().into_owned(),
        encoding: sample.encoding().to_string(),
        age_ns,
    }
}
