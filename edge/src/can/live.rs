//! Live SocketCAN input (Linux), with error frames enabled.
//!
//! Bus errors (error frames) are decoded into bus events and counted; they
//! never stop the source. The interface going down is reported as a
//! `Disconnected` fault and the source waits for it to come back.

use std::io;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use socketcan::{EmbeddedFrame, Frame, SocketOptions};

use softmesh_codec::can::bus_error::CAN_ERR_MASK;
use softmesh_codec::can::decoder::CanDecoder;
use softmesh_codec::can::protocol::{CanFrame, FrameKind, MAX_CLASSIC_LEN};
use softmesh_codec::source::{FaultKind, Source, SourceError, SourceEvent, SourceInfo};

/// Wait before reading again after the interface went down.
const RETRY_AFTER_DOWN: Duration = Duration::from_secs(1);

/// Reads one SocketCAN interface (e.g. `can0`) through the tokio socket.
#[derive(Debug)]
pub struct LiveCan {
    interface: String,
    socket: socketcan::tokio::CanSocket,
    decoder: CanDecoder,
    /// The interface is down; the next frame reports `Reconnected`.
    down: bool,
}

impl LiveCan {
    /// Opens `interface` with every error class enabled and kernel receive
    /// timestamps. The decoder's stream is renamed to the interface.
    ///
    /// Without kernel CAN support (no `AF_CAN`), or without the interface,
    /// this is [`SourceError::Unsupported`] with a message saying what is
    /// missing; other failures are [`SourceError::Io`].
    pub fn open(interface: &str, mut decoder: CanDecoder) -> Result<Self, SourceError> {
        let socket =
            socketcan::tokio::CanSocket::open(interface).map_err(|e| open_error(interface, e))?;
        configure(&socket).map_err(|source| SourceError::Io {
            what: format!("configuring SocketCAN socket on {interface}"),
            source,
        })?;
        decoder.set_stream(interface);
        Ok(Self {
            interface: interface.to_owned(),
            socket,
            decoder,
            down: false,
        })
    }

    /// The decoder (bus state, mapping).
    pub fn decoder(&self) -> &CanDecoder {
        &self.decoder
    }

    /// Handles a read error: `Ok` if the source should keep going.
    async fn read_failed(
        &mut self,
        error: io::Error,
        out: &mut Vec<SourceEvent>,
    ) -> Result<(), SourceError> {
        if !is_interface_down(&error) {
            return Err(SourceError::Io {
                what: format!("reading SocketCAN interface {}", self.interface),
                source: error,
            });
        }
        if !self.down {
            self.down = true;
            let detail = format!("interface {} is down: {error}", self.interface);
            out.push(self.decoder.fault(FaultKind::Disconnected, None, detail));
        }
        tokio::time::sleep(RETRY_AFTER_DOWN).await;
        Ok(())
    }

    fn frame_received(&mut self, frame: &CanFrame, out: &mut Vec<SourceEvent>) {
        if self.down {
            self.down = false;
            let detail = format!("interface {} is receiving again", self.interface);
            out.push(self.decoder.fault(FaultKind::Reconnected, None, detail));
        }
        self.decoder.decode(frame, None, out);
    }
}

impl Source for LiveCan {
    fn info(&self) -> SourceInfo {
        SourceInfo {
            name: format!("SocketCAN {}", self.interface),
            actuator_streams: self.decoder.streams(),
            finger_streams: Vec::new(),
        }
    }

    async fn next_events(&mut self, out: &mut Vec<SourceEvent>) -> Result<bool, SourceError> {
        let start_len = out.len();
        while out.len() == start_len {
            match self.socket.read_frame_with_timestamps().await {
                Ok((frame, stamps)) => {
                    let received = stamps.socket.unwrap_or_else(SystemTime::now);
                    let frame = from_socketcan(&frame, unix_ns(received));
                    self.frame_received(&frame, out);
                }
                Err(error) => self.read_failed(error, out).await?,
            }
        }
        Ok(true)
    }
}

/// Whether this machine's kernel can open CAN sockets at all (has `AF_CAN`
/// with `can_raw`). Opens and closes a socket bound to every interface.
pub fn socketcan_available() -> bool {
    use socketcan::Socket;
    match socketcan::CanSocket::open_iface(0) {
        Ok(_) => true,
        Err(e) => !is_no_kernel_support(&e),
    }
}

fn configure(socket: &socketcan::tokio::CanSocket) -> io::Result<()> {
    socket.set_error_filter_accept_all()?;
    socket.set_recv_timestamp(true)
}

/// Classifies an open failure: no kernel support or no such interface is
/// `Unsupported`, anything else is `Io`.
fn open_error(interface: &str, error: io::Error) -> SourceError {
    if is_no_kernel_support(&error) {
        return SourceError::Unsupported(no_kernel_support_message(interface, &error));
    }
    if error.raw_os_error() == Some(libc_errno::ENODEV) {
        if !socketcan_available() {
            return SourceError::Unsupported(no_kernel_support_message(interface, &error));
        }
        return SourceError::Unsupported(format!(
            "SocketCAN interface {interface} does not exist ({error}); bring it up \
             (`ip link set {interface} up type can bitrate 500000`, or for testing \
             `ip link add dev vcan0 type vcan`) or use --replay-candump FILE or the sim source"
        ));
    }
    SourceError::Io {
        what: format!("opening SocketCAN interface {interface}"),
        source: error,
    }
}

fn no_kernel_support_message(interface: &str, error: &io::Error) -> String {
    format!(
        "SocketCAN is not available on this machine: the kernel has no CAN support \
         (AF_CAN / PF_CAN, modules can and can_raw) so {interface} cannot be opened \
         ({error}); use --replay-candump FILE or the sim source"
    )
}

/// Errno values used here (Linux).
mod libc_errno {
    pub const ENODEV: i32 = 19;
    pub const ENETDOWN: i32 = 100;
    pub const EAFNOSUPPORT: i32 = 97;
    pub const EPROTONOSUPPORT: i32 = 93;
    pub const ENXIO: i32 = 6;
}

fn is_no_kernel_support(error: &io::Error) -> bool {
    matches!(
        error.raw_os_error(),
        Some(libc_errno::EAFNOSUPPORT | libc_errno::EPROTONOSUPPORT)
    )
}

/// The interface went down or away while reading.
fn is_interface_down(error: &io::Error) -> bool {
    matches!(
        error.raw_os_error(),
        Some(libc_errno::ENETDOWN | libc_errno::ENODEV | libc_errno::ENXIO)
    )
}

fn unix_ns(time: SystemTime) -> u64 {
    time.duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

/// Converts a socketcan frame to the library-free [`CanFrame`].
fn from_socketcan(frame: &socketcan::CanFrame, timestamp_ns: u64) -> CanFrame {
    let (kind, id) = match frame {
        socketcan::CanFrame::Data(f) => (FrameKind::Data, f.raw_id()),
        socketcan::CanFrame::Remote(f) => (FrameKind::Remote, f.raw_id()),
        socketcan::CanFrame::Error(f) => (FrameKind::Error, f.id_word() & CAN_ERR_MASK),
    };
    let payload = frame.data();
    let len = payload.len().min(MAX_CLASSIC_LEN);
    let mut data = [0u8; 8];
    data[..len].copy_from_slice(&payload[..len]);
    let len = match frame {
        socketcan::CanFrame::Remote(f) => f.dlc().min(MAX_CLASSIC_LEN),
        _ => len,
    };
    CanFrame {
        timestamp_ns,
        id,
        extended: kind != FrameKind::Error && frame.is_extended(),
        data,
        len: len as u8,
        kind,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use softmesh_codec::can::mapping::CanMapping;

    fn decoder() -> CanDecoder {
        CanDecoder::new("can0", CanMapping::joint("j1", &[1]).unwrap())
    }

    /// On this project's machines the kernel has no CAN support, and that
    /// must be a clear `Unsupported`; on a kernel with CAN the open may
    /// succeed or fail, but must not panic.
    #[test]
    fn opening_can_without_kernel_support_is_unsupported_and_names_socketcan() {
        let available = socketcan_available();
        // The probe above loads the `can` module if the kernel has one, and
        // that creates /proc/net/can: without it the kernel has no CAN.
        if !std::path::Path::new("/proc/net/can").exists() {
            assert!(
                !available,
                "no /proc/net/can, yet the AF_CAN probe succeeded"
            );
        }
        for interface in ["can0", "vcan0"] {
            let result = LiveCan::open(interface, decoder());
            if !available {
                match result {
                    Err(SourceError::Unsupported(message)) => {
                        assert!(message.contains("SocketCAN"), "{message}");
                        assert!(message.contains("AF_CAN"), "{message}");
                    }
                    other => panic!("{interface}: expected Unsupported, got {other:?}"),
                }
            }
        }
    }

    #[test]
    fn open_errors_are_classified_by_errno() {
        let afno = io::Error::from_raw_os_error(libc_errno::EAFNOSUPPORT);
        assert!(
            matches!(open_error("can0", afno), SourceError::Unsupported(m) if m.contains("SocketCAN"))
        );
        let denied = io::Error::from_raw_os_error(13);
        assert!(matches!(open_error("can0", denied), SourceError::Io { .. }));
        let nodev = io::Error::from_raw_os_error(libc_errno::ENODEV);
        assert!(
            matches!(open_error("can9", nodev), SourceError::Unsupported(m) if m.contains("can9"))
        );
    }

    #[test]
    fn read_errors_for_a_downed_interface_are_not_fatal() {
        assert!(is_interface_down(&io::Error::from_raw_os_error(
            libc_errno::ENETDOWN
        )));
        assert!(!is_interface_down(&io::Error::from_raw_os_error(9)));
    }

    #[test]
    fn socketcan_frames_convert_to_plain_frames() {
        use socketcan::{CanDataFrame, CanErrorFrame, CanRemoteFrame, StandardId};
        let id = StandardId::new(0x101).unwrap();
        let data = CanDataFrame::new(id, &[1, 2, 3, 4, 5, 6]).unwrap();
        let f = from_socketcan(&socketcan::CanFrame::Data(data), 42);
        assert_eq!(
            (f.id, f.extended, f.kind, f.len),
            (0x101, false, FrameKind::Data, 6)
        );
        assert_eq!(f.payload(), &[1, 2, 3, 4, 5, 6]);
        assert_eq!(f.timestamp_ns, 42);
        let remote = CanRemoteFrame::new_remote(id, 6).unwrap();
        let f = from_socketcan(&socketcan::CanFrame::Remote(remote), 0);
        assert_eq!((f.kind, f.len), (FrameKind::Remote, 6));
        let error = CanErrorFrame::new_error(0x44, &[0, 0x10]).unwrap();
        let f = from_socketcan(&socketcan::CanFrame::Error(error), 0);
        assert_eq!((f.kind, f.id, f.data[1]), (FrameKind::Error, 0x44, 0x10));
    }
}
