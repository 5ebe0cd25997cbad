//! [`Discovery`] over Zenoh liveliness: a token is a liveliness token, a
//! watch a liveliness subscriber plus one liveliness query for the tokens
//! already there.

use std::collections::BTreeSet;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use softmesh_schema::KeyExpr;
use tracing::{debug, warn};
use zenoh::sample::SampleKind;
use zenoh::Wait;

use super::{declare_err, ZenohTransport};
use crate::{Discovery, PresenceEvent, PresenceWatch, TransportError};

/// How long a new watch waits for the tokens already there.
pub const PRESENCE_QUERY_TIMEOUT: Duration = Duration::from_millis(300);

/// A Zenoh liveliness token; dropping it withdraws the presence.
pub struct ZenohToken {
    _token: zenoh::liveliness::LivelinessToken,
}

impl ZenohToken {
    pub(super) fn new(token: zenoh::liveliness::LivelinessToken) -> Self {
        Self { _token: token }
    }
}

/// A watch of Zenoh liveliness tokens.
pub struct ZenohPresenceWatch {
    state: Arc<Mutex<WatchState>>,
    _subscriber: zenoh::pubsub::Subscriber<()>,
}

/// What a watch knows, and the events it owes its caller.
struct WatchState {
    present: BTreeSet<String>,
    /// While the start-up query runs: keys that vanished meanwhile, so a
    /// late reply for one does not bring it back.
    vanished_during_query: Option<BTreeSet<String>>,
    on_change: Box<dyn Fn(&PresenceEvent) + Send + Sync>,
}

impl WatchState {
    fn appeared(&mut self, key: &str) {
        if let Some(vanished) = &mut self.vanished_during_query {
            vanished.remove(key);
        }
        if self.present.insert(key.to_owned()) {
            (self.on_change)(&PresenceEvent::Appeared(key.to_owned()));
        }
    }

    fn vanished(&mut self, key: &str) {
        if let Some(vanished) = &mut self.vanished_during_query {
            vanished.insert(key.to_owned());
        }
        if self.present.remove(key) {
            (self.on_change)(&PresenceEvent::Vanished(key.to_owned()));
        }
    }

    /// A start-up query's reply: present unless it vanished since.
    fn was_there(&mut self, key: &str) {
        let vanished = self
            .vanished_during_query
            .as_ref()
            .is_some_and(|v| v.contains(key));
        if !vanished {
            self.appeared(key);
        }
    }
}

fn lock(state: &Mutex<WatchState>) -> MutexGuard<'_, WatchState> {
    state.lock().unwrap_or_else(|p| p.into_inner())
}

impl Discovery for ZenohTransport {
    type Token = ZenohToken;
    type Watch = ZenohPresenceWatch;

    fn announce(&self, key: &KeyExpr) -> Result<ZenohToken, TransportError> {
        let token = self
            .session
            .liveliness()
            .declare_token(key.as_str().to_owned())
            .wait()
            .map_err(|e| declare_err("liveliness token", key, e))?;
        debug!(%key, "liveliness token declared");
        Ok(ZenohToken { _token: token })
    }

    fn watch(
        &self,
        keys: &KeyExpr,
        on_change: impl Fn(&PresenceEvent) + Send + Sync + 'static,
    ) -> Result<ZenohPresenceWatch, TransportError> {
        let state = Arc::new(Mutex::new(WatchState {
            present: BTreeSet::new(),
            vanished_during_query: Some(BTreeSet::new()),
            on_change: Box::new(on_change),
        }));
        let kept = state.clone();
        let subscriber = self
            .session
            .liveliness()
            .declare_subscriber(keys.as_str().to_owned())
            .callback(move |sample| {
                let key = sample.key_expr().as_str();
                match sample.kind() {
                    SampleKind::Put => lock(&kept).appeared(key),
                    SampleKind::Delete => lock(&kept).vanished(key),
                }
            })
            .wait()
            .map_err(|e| declare_err("liveliness subscriber", keys, e))?;
        self.query_present(keys, &state);
        lock(&state).vanished_during_query = None;
        Ok(ZenohPresenceWatch {
            state,
            _subscriber: subscriber,
        })
    }

    fn wait_for_link(&self, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        loop {
            let info = self.session.info();
            let routers = info.routers_zid().wait().next().is_some();
            if routers || info.peers_zid().wait().next().is_some() {
                return true;
            }
            if Instant::now() >= deadline {
                return false;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl ZenohTransport {
    /// Asks the mesh for the tokens under `keys` already declared. A
    /// failed query is not fatal: the subscriber learns tokens as they come.
    fn query_present(&self, keys: &KeyExpr, state: &Mutex<WatchState>) {
        let replies = match self
            .session
            .liveliness()
            .get(keys.as_str().to_owned())
            .timeout(PRESENCE_QUERY_TIMEOUT)
            .wait()
        {
            Ok(replies) => replies,
            Err(e) => {
                warn!(%keys, error = %e, "liveliness query failed; tokens will be learnt as they are announced");
                return;
            }
        };
        while let Ok(reply) = replies.recv() {
            if let Ok(sample) = reply.result() {
                lock(state).was_there(sample.key_expr().as_str());
            }
        }
    }
}

impl PresenceWatch for ZenohPresenceWatch {
    fn present(&self) -> Vec<String> {
        lock(&self.state).present.iter().cloned().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state() -> (WatchState, Arc<Mutex<Vec<PresenceEvent>>>) {
        let events = Arc::new(Mutex::new(Vec::new()));
        let log = events.clone();
        let state = WatchState {
            present: BTreeSet::new(),
            vanished_during_query: Some(BTreeSet::new()),
            on_change: Box::new(move |e| log.lock().unwrap().push(e.clone())),
        };
        (state, events)
    }

    #[test]
    fn a_token_heard_twice_appears_once() {
        let (mut state, events) = state();
        state.appeared("a");
        state.was_there("a");
        state.appeared("a");
        assert_eq!(
            *events.lock().unwrap(),
            [PresenceEvent::Appeared("a".into())]
        );
        assert_eq!(state.present.len(), 1);
    }

    #[test]
    fn a_late_query_reply_does_not_bring_back_a_token_that_vanished() {
        let (mut state, events) = state();
        state.appeared("a");
        state.vanished("a");
        state.was_there("a");
        assert!(state.present.is_empty());
        assert_eq!(
            *events.lock().unwrap(),
            [
                PresenceEvent::Appeared("a".into()),
                PresenceEvent::Vanished("a".into())
            ]
        );
    }

    #[test]
    fn a_token_that_vanished_and_came_back_during_the_query_stays() {
        let (mut state, _) = state();
        state.vanished("a");
        state.appeared("a");
        state.was_there("a");
        assert!(state.present.contains("a"));
    }

    #[test]
    fn a_vanish_of_an_unknown_token_is_no_event() {
        let (mut state, events) = state();
        state.vanished("a");
        assert!(events.lock().unwrap().is_empty());
    }
}
