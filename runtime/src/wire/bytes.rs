//! A message as bytes, for a transport that is not shared memory (the Zenoh bridge): the bytes
//! are the `#[repr(C)]` layout itself, so the receiving host reads exactly what the sender's
//! processes wrote and validates it as it would a local message.
//!
//! ```
//! use cadence::wire::bytes::{from_bytes, WireBytes};
//! use cadence::wire::Heartbeat;
//! let hb = Heartbeat { pid: 42, state: 1, ..Default::default() };
//! let back: Heartbeat = from_bytes(hb.as_bytes()).unwrap();
//! assert_eq!(back, hb);
//! assert!(from_bytes::<Heartbeat>(&hb.as_bytes()[1..]).is_err());
//! ```

use super::messages::*;

/// A wire message whose bytes are its whole value.
///
/// # Safety
/// Implemented only for `#[repr(C)]` types made of `u32`, `u64` and `f64` fields (and arrays of
/// them, and a [`Header`]) laid out without padding (the size assertions below hold it), so
/// every byte is initialised and every bit pattern of the right length is a value.
pub unsafe trait WireBytes: Copy + Default {
    /// The type's stable name on the wire (the iceoryx2 `type_name`).
    const WIRE_TYPE: &'static str;

    /// The message's bytes.
    fn as_bytes(&self) -> &[u8] {
        // SAFETY: `Self: WireBytes`, so every byte of the value is initialised.
        unsafe {
            core::slice::from_raw_parts(
                (self as *const Self).cast::<u8>(),
                core::mem::size_of::<Self>(),
            )
        }
    }
}

/// Why bytes are not a message of type `T`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum BytesError {
    /// Too few or too many bytes for the type.
    #[error("{type_name}: {found} bytes, expected {expected}")]
    Length {
        /// The type expected.
        type_name: &'static str,
        /// Bytes received.
        found: usize,
        /// The type's size.
        expected: usize,
    },
}

/// The message whose bytes these are (copied out; no alignment is assumed).
pub fn from_bytes<T: WireBytes>(bytes: &[u8]) -> Result<T, BytesError> {
    let expected = core::mem::size_of::<T>();
    if bytes.len() != expected {
        return Err(BytesError::Length {
            type_name: T::WIRE_TYPE,
            found: bytes.len(),
            expected,
        });
    }
    // SAFETY: the length is the type's size and, `T: WireBytes`, every bit pattern is a value;
    // `read_unaligned` makes no alignment assumption.
    Ok(unsafe { core::ptr::read_unaligned(bytes.as_ptr().cast::<T>()) })
}

macro_rules! wire_bytes {
    ($t:ty, $name:literal, $size:expr) => {
        // No padding: the size is the sum of the fields.
        const _: () = assert!(core::mem::size_of::<$t>() == $size);
        // SAFETY: see the trait; the assertion above proves the layout has no padding.
        unsafe impl WireBytes for $t {
            const WIRE_TYPE: &'static str = $name;
        }
    };
}

const H: usize = 4 * 4 + 5 * 8;
const D: usize = MAX_DOF * 8;
const P: usize = MAX_PLAN_STEPS;
const _: () = assert!(core::mem::size_of::<Header>() == H);
wire_bytes!(JointState, "cadence.JointState.v2", H + 16 + 3 * D);
wire_bytes!(JointCommand, "cadence.JointCommand.v2", H + 16 + D);
wire_bytes!(
    Plan,
    "cadence.Plan.v3",
    H + 32 + P * D + 4 * (P + 1) * D + P * D
);
wire_bytes!(Telemetry, "cadence.Telemetry.v2", H + 8 + 8 * D);
wire_bytes!(LoopStats, "cadence.LoopStats.v1", H + 32 + 9 * 8);
wire_bytes!(Heartbeat, "cadence.Heartbeat.v1", H + 8);
wire_bytes!(FaultEvent, "cadence.FaultEvent.v1", H + 24);
wire_bytes!(Lifecycle, "cadence.Lifecycle.v2", H + 32);

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::prelude::ZeroCopySend;

    fn same_name<T: WireBytes + ZeroCopySend>() {
        // SAFETY: `type_name` only returns the attribute's string.
        assert_eq!(T::WIRE_TYPE, unsafe { <T as ZeroCopySend>::type_name() });
    }

    #[test]
    fn wire_names_are_the_iceoryx2_type_names() {
        same_name::<JointState>();
        same_name::<JointCommand>();
        same_name::<Plan>();
        same_name::<Telemetry>();
        same_name::<LoopStats>();
        same_name::<Heartbeat>();
        same_name::<FaultEvent>();
        same_name::<Lifecycle>();
    }

    #[test]
    fn a_state_round_trips_through_its_bytes_and_a_short_one_is_refused() {
        let mut st = JointState::default();
        st.header.tick = 77;
        st.q[1] = -0.25;
        st.qd[2] = f64::NAN;
        let b = st.as_bytes().to_vec();
        let back: JointState = from_bytes(&b).unwrap();
        assert_eq!(back.header.tick, 77);
        assert_eq!(back.q[1], -0.25);
        assert!(
            back.qd[2].is_nan(),
            "a NaN arrives as a NaN, for validation to reject"
        );
        let e = from_bytes::<JointState>(&b[..b.len() - 8]).unwrap_err();
        assert!(e.to_string().contains("cadence.JointState.v2"), "{e}");
    }
}
