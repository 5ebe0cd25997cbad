//! SocketCAN error frames (Linux `include/uapi/linux/can/error.h`).
//!
//! The error class is a bit field in the frame id; `data[1]` details
//! controller problems. One error frame can report several classes, so it
//! may yield several [`CanErrorKind`]s, and it may move the controller to a
//! new [`BusState`].

use softmesh_schema::BusState;

use crate::source::CanErrorKind;

/// `CAN_ERR_FLAG`: marks an error frame in a SocketCAN id word.
pub const CAN_ERR_FLAG: u32 = 0x2000_0000;
/// `CAN_ERR_MASK`: the error-class bits of the id word.
pub const CAN_ERR_MASK: u32 = 0x1FFF_FFFF;

/// `CAN_ERR_LOSTARB`: lost arbitration.
pub const CAN_ERR_LOSTARB: u32 = 0x0000_0002;
/// `CAN_ERR_CRTL`: controller problems, details in `data[1]`.
pub const CAN_ERR_CRTL: u32 = 0x0000_0004;
/// `CAN_ERR_BUSOFF`: bus off.
pub const CAN_ERR_BUSOFF: u32 = 0x0000_0040;
/// `CAN_ERR_RESTARTED`: the controller restarted (back to error-active).
pub const CAN_ERR_RESTARTED: u32 = 0x0000_0100;

/// `CAN_ERR_CRTL_RX_OVERFLOW` (in `data[1]`).
pub const CAN_ERR_CRTL_RX_OVERFLOW: u8 = 0x01;
/// `CAN_ERR_CRTL_TX_OVERFLOW` (in `data[1]`).
pub const CAN_ERR_CRTL_TX_OVERFLOW: u8 = 0x02;
/// `CAN_ERR_CRTL_RX_PASSIVE` (in `data[1]`).
pub const CAN_ERR_CRTL_RX_PASSIVE: u8 = 0x10;
/// `CAN_ERR_CRTL_TX_PASSIVE` (in `data[1]`).
pub const CAN_ERR_CRTL_TX_PASSIVE: u8 = 0x20;
/// `CAN_ERR_CRTL_ACTIVE` (in `data[1]`): back to error-active.
pub const CAN_ERR_CRTL_ACTIVE: u8 = 0x40;

const CRTL_OVERFLOW: u8 = CAN_ERR_CRTL_RX_OVERFLOW | CAN_ERR_CRTL_TX_OVERFLOW;
const CRTL_PASSIVE: u8 = CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE;

/// What one error frame reports.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ErrorReport {
    /// Error kinds to count, in a fixed order (no duplicates).
    pub kinds: Vec<CanErrorKind>,
    /// Controller states the frame announces, in the order they apply.
    pub states: Vec<BusState>,
}

/// Classifies an error frame from its class bits (`id & CAN_ERR_MASK`) and
/// data bytes.
///
/// Bus-off, error-passive (controller RX/TX passive), lost arbitration and
/// controller RX/TX overflow each give their own kind; any other class bit
/// (protocol violation, ACK, transceiver, bus error, TX timeout, controller
/// warning, ...) gives one `Other`. A restart only changes the state.
pub fn classify_error_frame(class: u32, data: &[u8]) -> ErrorReport {
    let class = class & CAN_ERR_MASK;
    let crtl = if class & CAN_ERR_CRTL != 0 {
        data.get(1).copied().unwrap_or(0)
    } else {
        0
    };
    let mut report = ErrorReport::default();
    if class & CAN_ERR_LOSTARB != 0 {
        report.kinds.push(CanErrorKind::LostArbitration);
    }
    if class & CAN_ERR_CRTL != 0 {
        classify_controller(crtl, &mut report);
    }
    if class & CAN_ERR_BUSOFF != 0 {
        report.kinds.push(CanErrorKind::BusOff);
        report.states.push(BusState::BusOff);
    }
    if class & CAN_ERR_RESTARTED != 0 {
        report.states.push(BusState::ErrorActive);
    }
    if has_unclassified_bits(class, crtl) {
        report.kinds.push(CanErrorKind::Other);
    }
    report
}

/// Class bits without a kind of their own, or a controller report whose
/// details are unknown (warnings, or no detail at all).
fn has_unclassified_bits(class: u32, crtl: u8) -> bool {
    const CLASSIFIED: u32 = CAN_ERR_LOSTARB | CAN_ERR_CRTL | CAN_ERR_BUSOFF | CAN_ERR_RESTARTED;
    const CRTL_CLASSIFIED: u8 = CRTL_OVERFLOW | CRTL_PASSIVE | CAN_ERR_CRTL_ACTIVE;
    let crtl_unclassified = crtl & !CRTL_CLASSIFIED != 0 || crtl == 0;
    class & !CLASSIFIED != 0 || (class & CAN_ERR_CRTL != 0 && crtl_unclassified)
}

fn classify_controller(crtl: u8, report: &mut ErrorReport) {
    if crtl & CRTL_OVERFLOW != 0 {
        report.kinds.push(CanErrorKind::ControllerOverflow);
    }
    if crtl & CRTL_PASSIVE != 0 {
        report.kinds.push(CanErrorKind::ErrorPassive);
        report.states.push(BusState::ErrorPassive);
    }
    if crtl & CAN_ERR_CRTL_ACTIVE != 0 {
        report.states.push(BusState::ErrorActive);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use CanErrorKind::*;

    fn crtl(bits: u8) -> [u8; 8] {
        [0, bits, 0, 0, 0, 0, 0, 0]
    }

    #[test]
    fn bus_off_is_a_kind_and_a_state() {
        let r = classify_error_frame(CAN_ERR_BUSOFF, &[0; 8]);
        assert_eq!(r.kinds, vec![BusOff]);
        assert_eq!(r.states, vec![BusState::BusOff]);
    }

    #[test]
    fn controller_passive_and_overflow_bits_in_data_1() {
        let r = classify_error_frame(CAN_ERR_CRTL, &crtl(CAN_ERR_CRTL_RX_PASSIVE));
        assert_eq!(r.kinds, vec![ErrorPassive]);
        assert_eq!(r.states, vec![BusState::ErrorPassive]);
        let r = classify_error_frame(CAN_ERR_CRTL, &crtl(CAN_ERR_CRTL_TX_OVERFLOW));
        assert_eq!(r.kinds, vec![ControllerOverflow]);
        assert!(r.states.is_empty());
        let r = classify_error_frame(
            CAN_ERR_CRTL,
            &crtl(CAN_ERR_CRTL_RX_OVERFLOW | CAN_ERR_CRTL_TX_PASSIVE),
        );
        assert_eq!(r.kinds, vec![ControllerOverflow, ErrorPassive]);
    }

    #[test]
    fn one_frame_can_report_several_classes() {
        let class = CAN_ERR_LOSTARB | CAN_ERR_CRTL | CAN_ERR_BUSOFF;
        let r = classify_error_frame(class, &crtl(CAN_ERR_CRTL_RX_OVERFLOW));
        assert_eq!(r.kinds, vec![LostArbitration, ControllerOverflow, BusOff]);
        assert_eq!(r.states, vec![BusState::BusOff]);
    }

    #[test]
    fn restart_and_crtl_active_return_to_error_active_without_counting() {
        let r = classify_error_frame(CAN_ERR_RESTARTED, &[0; 8]);
        assert!(r.kinds.is_empty());
        assert_eq!(r.states, vec![BusState::ErrorActive]);
        let r = classify_error_frame(CAN_ERR_CRTL, &crtl(CAN_ERR_CRTL_ACTIVE));
        assert!(r.kinds.is_empty());
        assert_eq!(r.states, vec![BusState::ErrorActive]);
    }

    #[test]
    fn unclassified_bits_count_once_as_other() {
        // CAN_ERR_PROT | CAN_ERR_ACK | CAN_ERR_BUSERROR
        let r = classify_error_frame(0x08 | 0x20 | 0x80, &[0; 8]);
        assert_eq!(r.kinds, vec![Other]);
        // Controller warning only (CAN_ERR_CRTL_RX_WARNING).
        let r = classify_error_frame(CAN_ERR_CRTL, &crtl(0x04));
        assert_eq!(r.kinds, vec![Other]);
        // The flag itself is not a class.
        let r = classify_error_frame(CAN_ERR_FLAG | CAN_ERR_LOSTARB, &[0; 8]);
        assert_eq!(r.kinds, vec![LostArbitration]);
    }
}
