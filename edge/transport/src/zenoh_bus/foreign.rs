//! Keys outside softmesh's key space, for a process that speaks another
//! protocol's conventions over the same session (the fusion process's ROS 2
//! topics, rmw_zenoh's `<domain>/<topic>/<type>/<hash>` keys and
//! `@ros2_lv/...` liveliness tokens). The caller builds the keys; Zenoh
//! checks them when they are declared.

use zenoh::qos::{CongestionControl, Reliability};
use zenoh::Wait;

use super::{ZenohToken, ZenohTransport, NAME};
use crate::TransportError;

/// Publishes on one foreign key, every sample with an attachment.
pub struct ForeignPublisher {
    key: String,
    publisher: zenoh::pubsub::Publisher<'static>,
}

fn declare_err(role: &'static str, key: &str, e: impl std::fmt::Display) -> TransportError {
    TransportError::Declare {
        transport: NAME,
        role,
        key: key.to_owned(),
        detail: e.to_string(),
    }
}

impl ZenohTransport {
    /// A reliable publisher on the foreign key `key` that drops a sample
    /// rather than block when the network is congested (keep-last: the
    /// next sample supersedes it).
    pub fn foreign_publisher(&self, key: &str) -> Result<ForeignPublisher, TransportError> {
        let publisher = self
            .session
            .declare_publisher(key.to_owned())
            .reliability(Reliability::Reliable)
            .congestion_control(CongestionControl::Drop)
            .wait()
            .map_err(|e| declare_err("publisher", key, e))?;
        Ok(ForeignPublisher {
            key: key.to_owned(),
            publisher,
        })
    }

    /// A liveliness token on the foreign key `key`, held until dropped.
    pub fn announce_foreign(&self, key: &str) -> Result<ZenohToken, TransportError> {
        let token = self
            .session
            .liveliness()
            .declare_token(key.to_owned())
            .wait()
            .map_err(|e| declare_err("liveliness token", key, e))?;
        Ok(ZenohToken::new(token))
    }
}

impl ForeignPublisher {
    /// Sends `payload` with `attachment`.
    pub fn put_with_attachment(
        &self,
        payload: Vec<u8>,
        attachment: Vec<u8>,
    ) -> Result<(), TransportError> {
        self.publisher
            .put(payload)
            .attachment(attachment)
            .wait()
            .map_err(|e| TransportError::Publish {
                transport: NAME,
                key: self.key.clone(),
                detail: e.to_string(),
            })
    }

    /// The key it publishes on.
    pub fn key(&self) -> &str {
        &self.key
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::*;
    use crate::ZenohSettings;

    /// One session publishes on a foreign key and declares a foreign token;
    /// a second session sees the token and receives the payload with its
    /// attachment, byte for byte.
    #[test]
    fn a_foreign_sample_arrives_with_its_attachment_and_the_token_is_seen() {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let endpoint = format!("tcp/127.0.0.1:{port}");
        let a =
            ZenohTransport::open(&ZenohSettings::loopback(vec![endpoint.clone()], vec![])).unwrap();
        let b = ZenohTransport::open(&ZenohSettings::loopback(vec![], vec![endpoint])).unwrap();
        let key =
            format!("0/softmesh/test{port}/pose/geometry_msgs::msg::dds_::PoseStamped_/RIHS01_x");
        let token_key = format!("@ros2_lv/0/{}/0/0/NN/%/%/test{port}", a.id());
        let _token = a.announce_foreign(&token_key).unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        let _sub = b
            .session
            .declare_subscriber(key.clone())
            .callback(move |s| {
                let attachment = s.attachment().map(|a| a.to_bytes().into_owned());
                let _ = tx.send((s.payload().to_bytes().into_owned(), attachment));
            })
            .wait()
            .unwrap();
        let publisher = a.foreign_publisher(&key).unwrap();
        let got = (0..200).find_map(|_| {
            publisher
                .put_with_attachment(vec![1, 2, 3], vec![9, 8])
                .unwrap();
            rx.recv_timeout(Duration::from_millis(50)).ok()
        });
        assert_eq!(got, Some((vec![1, 2, 3], Some(vec![9, 8]))));
        let tokens: Vec<String> = b
            .session
            .liveliness()
            .get(format!("@ros2_lv/0/{}/**", a.id()))
            .timeout(Duration::from_secs(5))
            .wait()
            .unwrap()
            .iter()
            .filter_map(|r| r.result().ok().map(|s| s.key_expr().as_str().to_owned()))
            .collect();
        assert_eq!(tokens, [token_key]);
    }
}
