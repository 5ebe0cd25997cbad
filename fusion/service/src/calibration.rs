//! Calibration as versioned data on the mesh: the calibration each device
//! is fused with, served on `softmesh/<site>/calibration/<device>` (JSON
//! by default: id, `fitted_from`, TOML text, parsed file; `?format=toml`
//! the TOML text alone; `?at=<time>` the one in force then), and a new one
//! taken from a put on `softmesh/<site>/admin/<node>/calibration` (the
//! file's TOML text): checked at once, put in force at the next cycle
//! boundary ([`FusionNode::push_calibration`]). Only an admin role should
//! be allowed to put on `softmesh/<site>/admin/**`.

use std::sync::{Arc, Mutex};

use softmesh_fusion::node::{CalibrationAnswer, FusionNode};
use softmesh_fusion::query::CalibrationFormat;
use softmesh_schema::{keys, KeyExpr, Mesh};
use softmesh_transport::{
    now_ns, Query, QueryReply, QueryRequest, QueryResult, Subscriber, Transport, TransportError,
    ZenohTransport,
};
use tracing::{info, warn};

fn key_error(what: String, e: softmesh_schema::SchemaError) -> TransportError {
    TransportError::Key {
        transport: "zenoh",
        key: what,
        detail: e.to_string(),
    }
}

/// Serves `softmesh/<site>/calibration/<device>` for every device of
/// `devices` until the returned server is dropped.
pub fn declare_calibration_queryable(
    zenoh: &ZenohTransport,
    mesh: &Mesh,
    node: Arc<Mutex<FusionNode>>,
    devices: &[String],
) -> Result<<ZenohTransport as Query>::Server, TransportError> {
    let selector =
        keys::calibration_all(mesh).map_err(|e| key_error(format!("{mesh}/calibration/*"), e))?;
    let served: Vec<(String, KeyExpr)> = devices
        .iter()
        .map(|d| {
            keys::calibration(mesh, d)
                .map(|k| (d.clone(), k))
                .map_err(|e| key_error(d.clone(), e))
        })
        .collect::<Result<_, _>>()?;
    zenoh.serve(&selector, move |request| answer(request, &node, &served))
}

fn answer(
    request: &QueryRequest,
    node: &Mutex<FusionNode>,
    served: &[(String, KeyExpr)],
) -> QueryResult {
    let found = {
        let node = match node.lock() {
            Ok(node) => node,
            Err(poisoned) => poisoned.into_inner(),
        };
        node.handle_calibration_query(now_ns(), &request.parameters)
    }
    .map_err(|e| e.to_string())?;
    let replies: Vec<QueryReply> = served
        .iter()
        .filter(|(_, key)| request.asks_for(key))
        .map(|(device, key)| reply(device, key, &found))
        .collect::<Result<_, _>>()?;
    if replies.is_empty() {
        return Err(format!("no fused device matches {}", request.key_expr));
    }
    Ok(replies)
}

fn reply(device: &str, key: &KeyExpr, found: &CalibrationAnswer) -> Result<QueryReply, String> {
    let calibration = &found.calibration;
    let (payload, encoding) = match found.format {
        CalibrationFormat::Json => (
            calibration.describe(device).to_string().into_bytes(),
            "application/json",
        ),
        CalibrationFormat::Toml => match &calibration.toml {
            Some(text) => (text.clone().into_bytes(), "application/toml"),
            None => {
                return Err(format!(
                    "calibration {} was not read from a file (built in or computed): \
                     ask format=json",
                    calibration.id
                ))
            }
        },
    };
    Ok(QueryReply {
        key: key.as_str().to_owned(),
        payload,
        encoding: encoding.to_owned(),
        age_ns: None,
    })
}

/// The subscription to pushed calibrations of fusion process `node`.
pub struct CalibrationInbox {
    subscriber: <ZenohTransport as Transport>::Subscriber,
}

impl CalibrationInbox {
    pub fn open(zenoh: &ZenohTransport, mesh: &Mesh, node: &str) -> Result<Self, TransportError> {
        let key = keys::calibration_push(mesh, node)
            .map_err(|e| key_error(format!("{mesh}/admin/{node}/calibration"), e))?;
        info!(%key, "a put of a calibration file here replaces the calibration (admin only)");
        Ok(Self {
            subscriber: zenoh.subscriber(&key)?,
        })
    }

    /// Hands every calibration pushed since the last call to `node`.
    pub fn deliver(&mut self, node: &Mutex<FusionNode>) {
        while let Ok(Some(envelope)) = self.subscriber.try_recv() {
            let mut node = match node.lock() {
                Ok(node) => node,
                Err(poisoned) => poisoned.into_inner(),
            };
            match node.push_calibration(&envelope.payload) {
                Ok(id) => {
                    info!(calibration = %id, "calibration pushed: in force from the next cycle")
                }
                Err(e) => warn!(error = %e, "pushed calibration refused; the one in force stays"),
            }
        }
    }
}
