//! The agent's device descriptions on the mesh: one queryable per device,
//! `softmesh/<site>/device/<device>`, answering its
//! [`DeviceDescription`] (the codec's bytes, or the JSON form with
//! `?format=json`).

use softmesh_schema::codec;
use softmesh_schema::{keys, DeviceDescription, Mesh};
use softmesh_transport::{MeshOutput, Query, QueryReply, QueryResult, ZenohTransport};

use super::AgentError;

/// A running description server; dropping it stops serving.
pub(super) type DescriptionServer = <ZenohTransport as Query>::Server;

/// Serves each description on its device's key until the servers are
/// dropped; none without Zenoh.
pub(super) fn serve_descriptions(
    output: &MeshOutput,
    mesh: &Mesh,
    descriptions: &[DeviceDescription],
) -> Result<Vec<DescriptionServer>, AgentError> {
    let Some(zenoh) = output.zenoh() else {
        return Ok(Vec::new());
    };
    let mut servers = Vec::new();
    for description in descriptions {
        let key = keys::device(mesh, &description.device)?;
        let answer = description.clone();
        let reply_key = key.as_str().to_owned();
        servers.push(zenoh.serve(&key, move |request| {
            reply(&reply_key, &answer, &request.parameters)
        })?);
    }
    Ok(servers)
}

/// How a query asks for its answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Postcard,
    Json,
}

/// `format=json` or `format=postcard` among `;`- or `&`-separated
/// parameters (default postcard); any other format is refused.
fn format_of(parameters: &str) -> Result<Format, String> {
    let mut format = Format::Postcard;
    for parameter in parameters.split([';', '&']).filter(|p| !p.is_empty()) {
        match parameter.split_once('=') {
            Some(("format", "json")) => format = Format::Json,
            Some(("format", "postcard")) => format = Format::Postcard,
            Some(("format", other)) => {
                return Err(format!("unknown format {other:?}: use json or postcard"))
            }
            _ => {}
        }
    }
    Ok(format)
}

fn reply(key: &str, description: &DeviceDescription, parameters: &str) -> QueryResult {
    let (payload, encoding) = match format_of(parameters)? {
        Format::Postcard => (
            codec::encode(description).map_err(|e| e.to_string())?,
            codec::encoding_name::<DeviceDescription>(),
        ),
        Format::Json => (
            codec::to_json(description)
                .map_err(|e| e.to_string())?
                .into_bytes(),
            codec::json_encoding_name::<DeviceDescription>(),
        ),
    };
    Ok(vec![QueryReply {
        key: key.to_owned(),
        payload,
        encoding,
        age_ns: None,
    }])
}

#[cfg(test)]
mod tests {
    use super::*;
    use softmesh_schema::{DescribedKind, GripperGeometry, SourceId, Stamp};

    fn gripper() -> DeviceDescription {
        DeviceDescription {
            stamp: Stamp::new(SourceId::new("edge").unwrap(), 1, 1),
            device: "gripper".into(),
            kind: DescribedKind::Gripper,
            sensors: vec!["finger_a".into(), "finger_b".into()],
            joint: None,
            gripper: Some(GripperGeometry { finger_segments: 3 }),
        }
    }

    #[test]
    fn a_query_gets_the_codec_bytes_or_the_json_form_and_a_bad_format_is_refused() {
        let key = "softmesh/lab/device/gripper";
        let binary = reply(key, &gripper(), "").unwrap();
        assert_eq!(
            codec::decode::<DeviceDescription>(&binary[0].payload).unwrap(),
            gripper()
        );
        let json = reply(key, &gripper(), "format=json").unwrap();
        let text = String::from_utf8(json[0].payload.clone()).unwrap();
        assert_eq!(
            codec::from_json::<DeviceDescription>(&text).unwrap(),
            gripper()
        );
        assert!(json[0].encoding.starts_with("application/json"));
        assert!(reply(key, &gripper(), "format=xml").is_err());
    }
}
