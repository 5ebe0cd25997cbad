//! One thread waiting for many iceoryx2 subscriptions at once.
//!
//! A [`SubscriptionWaiter`] owns one thread and one iceoryx2 [`WaitSet`]
//! (epoll on Linux) holding the event listener of every attached
//! subscription. When listeners are ready the thread consumes their
//! notifications, then drains each ready subscription in publication order
//! into the sink, at most [`BURST`] samples at a time per subscription and
//! round robin among those that still hold samples, so one busy stream
//! cannot starve the others and no stream is reordered. It sleeps only
//! when every subscription is empty, with no timeout: a sample wakes it
//! through its publisher's notification, an attach or detach through a
//! socket of its own.
//!
//! Attaching and detaching take effect on the waiting thread: the
//! [`WaitSet`]'s attachments borrow the listeners they watch, so the
//! thread rebuilds it when the set changes (route changes are rare; the
//! data path never rebuilds).

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::os::fd::AsRawFd;
use std::os::unix::net::UnixDatagram;
use std::sync::mpsc::{self, Receiver, Sender, TryRecvError};
use std::thread::JoinHandle;
use std::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use tracing::warn;

use super::{IceoryxSubscriber, Ipc, ShmReader};
use crate::{Envelope, TransportError};

/// Most samples taken from one subscription before the others get a turn.
pub const BURST: usize = 64;

/// Pause after the WaitSet itself failed, so a broken one cannot spin.
const RETRY_AFTER_FAILURE: Duration = Duration::from_millis(10);

/// Names one attached subscription ([`SubscriptionWaiter::attach`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct AttachmentId(u64);

enum Command {
    Attach(AttachmentId, Box<Attached>),
    Detach(AttachmentId),
    Stop,
}

/// A subscription as the waiting thread keeps it: its listener (watched
/// by the WaitSet) apart from its reader (drained), so the reader can be
/// used mutably while the WaitSet borrows the listener.
struct Attached {
    listener: Listener<Ipc>,
    reader: ShmReader,
}

/// One thread draining every attached iceoryx2 subscription into a sink.
pub struct SubscriptionWaiter {
    commands: Sender<Command>,
    wake: UnixDatagram,
    next_id: u64,
    thread: Option<JoinHandle<()>>,
}

impl SubscriptionWaiter {
    /// Starts the waiting thread. `sink` receives every sample of every
    /// attached subscription on that thread, in order per subscription;
    /// returning [`ControlFlow::Break`] stops the thread (its consumer is
    /// gone).
    pub fn spawn<F>(name: &str, sink: F) -> Result<Self, TransportError>
    where
        F: FnMut(Envelope) -> ControlFlow<()> + Send + 'static,
    {
        let (wake, woken) = UnixDatagram::pair().map_err(|e| open_err(&e))?;
        wake.set_nonblocking(true).map_err(|e| open_err(&e))?;
        woken.set_nonblocking(true).map_err(|e| open_err(&e))?;
        let woken = WakeSocket::new(woken)?;
        let (commands, inbox) = mpsc::channel();
        let thread = std::thread::Builder::new()
            .name(name.to_owned())
            .spawn(move || run(&inbox, &woken, sink))
            .map_err(|e| open_err(&e))?;
        Ok(Self {
            commands,
            wake,
            next_id: 0,
            thread: Some(thread),
        })
    }

    /// Hands `subscriber` to the waiting thread. It must be an event
    /// subscriber ([`crate::Transport::subscriber`]): a polling one has no
    /// listener to wait on.
    pub fn attach(
        &mut self,
        subscriber: IceoryxSubscriber,
    ) -> Result<AttachmentId, TransportError> {
        let IceoryxSubscriber { reader, listener } = subscriber;
        let Some(listener) = listener else {
            return Err(TransportError::Declare {
                transport: super::NAME,
                role: "subscriber",
                key: reader.key.clone(),
                detail: "a polling subscriber has no listener to wait on".into(),
            });
        };
        let id = AttachmentId(self.next_id);
        self.next_id += 1;
        self.send(Command::Attach(id, Box::new(Attached { listener, reader })));
        Ok(id)
    }

    /// Stops delivering the subscription `id` and drops it (on the waiting
    /// thread, before it next waits). Unknown ids are ignored.
    pub fn detach(&mut self, id: AttachmentId) {
        self.send(Command::Detach(id));
    }

    fn send(&self, command: Command) {
        // The thread is gone only after its sink broke (nobody consumes):
        // nothing to deliver to, so nothing to report.
        if self.commands.send(command).is_ok() {
            // A full socket already holds a wake-up; nothing is lost.
            let _ = self.wake.send(&[1]);
        }
    }
}

impl Drop for SubscriptionWaiter {
    /// Stops the thread and waits for it, so no subscription outlives the
    /// waiter.
    fn drop(&mut self) {
        self.send(Command::Stop);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// The waiting thread's end of the wake-up socket, as a WaitSet attachment.
#[derive(Debug)]
struct WakeSocket {
    socket: UnixDatagram,
    /// Borrowed descriptor of `socket` (which owns and closes it).
    fd: FileDescriptor,
}

impl WakeSocket {
    fn new(socket: UnixDatagram) -> Result<Self, TransportError> {
        let fd = FileDescriptor::non_owning_new(socket.as_raw_fd()).ok_or_else(|| {
            TransportError::Open {
                transport: super::NAME,
                detail: "the waiter's wake-up socket has no valid descriptor".into(),
            }
        })?;
        Ok(Self { socket, fd })
    }

    /// Reads every pending wake-up.
    fn drain(&self) {
        let mut byte = [0u8; 16];
        while self.socket.recv(&mut byte).is_ok() {}
    }
}

impl FileDescriptorBased for WakeSocket {
    fn file_descriptor(&self) -> &FileDescriptor {
        &self.fd
    }
}

impl SynchronousMultiplexing for WakeSocket {}

fn open_err(e: &dyn std::fmt::Display) -> TransportError {
    TransportError::Open {
        transport: super::NAME,
        detail: format!("subscription waiter: {e}"),
    }
}

/// What the waiting thread does next.
enum Next {
    /// The attachments (may have) changed: apply them, rebuild the WaitSet.
    Rebuild,
    Stop,
}

fn run<F>(inbox: &Receiver<Command>, woken: &WakeSocket, mut sink: F)
where
    F: FnMut(Envelope) -> ControlFlow<()>,
{
    let mut ids: Vec<AttachmentId> = Vec::new();
    let mut listeners: Vec<Listener<Ipc>> = Vec::new();
    let mut readers: Vec<ShmReader> = Vec::new();
    loop {
        if let Next::Stop = apply_commands(inbox, &mut ids, &mut listeners, &mut readers) {
            return;
        }
        if let Next::Stop = wait_on(&listeners, &mut readers, woken, &mut sink) {
            return;
        }
    }
}

/// Applies every queued command; `Stop` when asked to or when the waiter
/// is gone.
fn apply_commands(
    inbox: &Receiver<Command>,
    ids: &mut Vec<AttachmentId>,
    listeners: &mut Vec<Listener<Ipc>>,
    readers: &mut Vec<ShmReader>,
) -> Next {
    loop {
        match inbox.try_recv() {
            Ok(Command::Attach(id, attached)) => {
                let Attached { listener, reader } = *attached;
                ids.push(id);
                listeners.push(listener);
                readers.push(reader);
            }
            Ok(Command::Detach(id)) => {
                if let Some(i) = ids.iter().position(|&x| x == id) {
                    ids.remove(i);
                    listeners.remove(i);
                    readers.remove(i);
                }
            }
            Ok(Command::Stop) | Err(TryRecvError::Disconnected) => return Next::Stop,
            Err(TryRecvError::Empty) => return Next::Rebuild,
        }
    }
}

/// Waits on a WaitSet of `listeners` (and the wake-up socket) and drains
/// what becomes ready until a command arrives.
fn wait_on<F>(
    listeners: &[Listener<Ipc>],
    readers: &mut [ShmReader],
    woken: &WakeSocket,
    sink: &mut F,
) -> Next
where
    F: FnMut(Envelope) -> ControlFlow<()>,
{
    let waitset = match WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
    {
        Ok(waitset) => waitset,
        Err(e) => {
            warn!(error = ?e, "iceoryx2 WaitSet could not be created; retrying");
            std::thread::sleep(RETRY_AFTER_FAILURE);
            return Next::Rebuild;
        }
    };
    let Ok(wake_guard) = waitset.attach_notification(woken) else {
        warn!("the waiter's wake-up socket could not be attached; retrying");
        std::thread::sleep(RETRY_AFTER_FAILURE);
        return Next::Rebuild;
    };
    let mut guards = Vec::with_capacity(listeners.len());
    let mut index = BTreeMap::new();
    let mut unwatched = Vec::new();
    for (i, listener) in listeners.iter().enumerate() {
        match waitset.attach_notification(listener) {
            Ok(guard) => {
                index.insert(WaitSetAttachmentId::from_guard(&guard), i);
                guards.push(guard);
            }
            // Not watched, but drained every few milliseconds below.
            Err(e) => {
                warn!(key = readers[i].key.as_str(), error = ?e,
                    "iceoryx2 listener could not be attached to the WaitSet: polling it");
                unwatched.push(i);
            }
        }
    }
    // Samples may have arrived before the attach: drain everything once.
    let mut backlog = Backlog::all(listeners.len());
    let mut ready = Vec::new();
    let mut failing = false;
    loop {
        let mut commands = false;
        let timeout = match (backlog.is_empty(), unwatched.is_empty()) {
            (false, _) => Duration::ZERO,
            (true, true) => Duration::MAX,
            (true, false) => RETRY_AFTER_FAILURE,
        };
        let result = waitset.wait_and_process_once_with_timeout(
            |id| {
                if id.has_event_from(&wake_guard) {
                    commands = true;
                } else if let Some(&i) = index.get(&id) {
                    ready.push(i);
                }
                CallbackProgression::Continue
            },
            timeout,
        );
        match result {
            Ok(_) => failing = false,
            Err(e) => {
                if !failing {
                    warn!(error = ?e, "iceoryx2 WaitSet wait failed; retrying");
                }
                failing = true;
                std::thread::sleep(RETRY_AFTER_FAILURE);
            }
        }
        // Consume the notifications before draining: a sample sent after
        // the drain then notifies anew instead of being waited past.
        for i in ready.drain(..) {
            if let Err(e) = listeners[i].try_wait(|_| {}) {
                warn!(key = readers[i].key.as_str(), error = ?e, "iceoryx2 listener failed");
            }
            backlog.push(i);
        }
        unwatched.iter().for_each(|&i| backlog.push(i));
        if backlog.drain_round(readers, sink).is_break() {
            return Next::Stop;
        }
        if commands {
            woken.drain();
            return Next::Rebuild;
        }
    }
}

/// The subscriptions that may hold samples, in the order they became
/// ready, each once.
struct Backlog {
    order: Vec<usize>,
    queued: Vec<bool>,
}

impl Backlog {
    fn all(len: usize) -> Self {
        Self {
            order: (0..len).collect(),
            queued: vec![true; len],
        }
    }

    fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    fn push(&mut self, i: usize) {
        if !self.queued[i] {
            self.queued[i] = true;
            self.order.push(i);
        }
    }

    /// Takes up to [`BURST`] samples from each queued subscription, in
    /// order; keeps queued those that may hold more.
    fn drain_round<F>(&mut self, readers: &mut [ShmReader], sink: &mut F) -> ControlFlow<()>
    where
        F: FnMut(Envelope) -> ControlFlow<()>,
    {
        let mut flow = ControlFlow::Continue(());
        let queued = &mut self.queued;
        self.order.retain(|&i| {
            let more = flow.is_continue() && {
                let (more, next) = drain_one(&mut readers[i], sink);
                flow = next;
                more
            };
            queued[i] = more || flow.is_break();
            queued[i]
        });
        flow
    }
}

/// Takes up to [`BURST`] samples from `reader` into `sink`: whether it may
/// hold more, and whether the sink wants more.
fn drain_one<F>(reader: &mut ShmReader, sink: &mut F) -> (bool, ControlFlow<()>)
where
    F: FnMut(Envelope) -> ControlFlow<()>,
{
    for _ in 0..BURST {
        match reader.receive() {
            Ok(Some(envelope)) => {
                reader.failing = false;
                if sink(envelope).is_break() {
                    return (true, ControlFlow::Break(()));
                }
            }
            Ok(None) => {
                reader.failing = false;
                return (false, ControlFlow::Continue(()));
            }
            // Logged when it starts; tried again on the next notification.
            Err(e) => {
                if !reader.failing {
                    warn!(error = %e, "iceoryx2 subscriber failed; retrying");
                }
                reader.failing = true;
                return (false, ControlFlow::Continue(()));
            }
        }
    }
    (true, ControlFlow::Continue(()))
}
