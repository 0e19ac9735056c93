//! FMU states: what `fmi2GetFMUstate` copies, and the byte format of `fmi2SerializeFMUstate`.
//!
//! Byte format, version 2 (all integers little-endian):
//!
//! | offset | size | content |
//! |---|---|---|
//! | 0 | 8 | magic `b"FMI2RSST"` |
//! | 8 | 4 | format version (`u32`, = 2) |
//! | 12 | 36 | GUID of the table, ASCII |
//! | 48 | 8 | payload length `n` (`u64`) |
//! | 56 | 8 | first 8 bytes of SHA-256 of the payload |
//! | 64 | n | payload: `postcard` encoding of [`Snapshot`] |
//!
//! A blob is accepted only if its size is exactly `64 + n` and every header field matches.
//! postcard is positional: a change of the layout of a model's state changes the version
//! (2: the plant's state grouped by component; version 1 states are refused).

use crate::state_machine::Phase;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// The magic bytes at the start of a serialized state.
pub const STATE_MAGIC: [u8; 8] = *b"FMI2RSST";
/// The format version written and accepted (shared by both FMUs).
pub const STATE_FORMAT_VERSION: u32 = 2;
/// Size of the header before the payload.
pub const STATE_HEADER_LEN: usize = 64;

/// The glue's own part of an FMU state: state-machine phase and time bookkeeping.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GlueState {
    /// State-machine phase.
    pub phase: Phase,
    /// Current communication time (end of the last step).
    pub time: f64,
    /// `startTime` of `fmi2SetupExperiment`.
    pub start_time: f64,
    /// `stopTime`, if defined.
    pub stop_time: Option<f64>,
    /// `tolerance`, if defined.
    pub tolerance: Option<f64>,
    /// Answer to `fmi2LastSuccessfulTime`.
    pub last_successful_time: f64,
    /// Answer to `fmi2Terminated`.
    pub terminate_requested: bool,
    /// Size of the first step (enforced when the model cannot handle variable steps).
    pub first_step_size: Option<f64>,
}

impl GlueState {
    /// The state right after `fmi2Instantiate`.
    pub fn instantiated() -> Self {
        GlueState {
            phase: Phase::Instantiated,
            time: 0.0,
            start_time: 0.0,
            stop_time: None,
            tolerance: None,
            last_successful_time: 0.0,
            terminate_requested: false,
            first_step_size: None,
        }
    }
}

/// Everything `fmi2GetFMUstate` saves: the glue's bookkeeping and the model value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot<M> {
    /// Glue part.
    pub glue: GlueState,
    /// Model part.
    pub model: M,
}

/// Serializes a snapshot into the versioned format.
pub fn serialize_snapshot<M: Serialize>(
    snapshot: &Snapshot<M>,
    guid: &str,
) -> Result<Vec<u8>, String> {
    let payload = postcard::to_stdvec(snapshot)
        .map_err(|e| format!("the model state cannot be serialized: {e}"))?;
    let guid_bytes = guid.as_bytes();
    if guid_bytes.len() != 36 {
        return Err(format!("GUID '{guid}' is not 36 characters long"));
    }
    let mut out = Vec::with_capacity(STATE_HEADER_LEN + payload.len());
    out.extend_from_slice(&STATE_MAGIC);
    out.extend_from_slice(&STATE_FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(guid_bytes);
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&Sha256::digest(&payload)[..8]);
    out.extend_from_slice(&payload);
    Ok(out)
}

/// Reads a blob written by [`serialize_snapshot`], checking magic, version, GUID, size and
/// checksum before decoding.
pub fn deserialize_snapshot<M: for<'de> Deserialize<'de>>(
    bytes: &[u8],
    guid: &str,
) -> Result<Snapshot<M>, String> {
    if bytes.len() < STATE_HEADER_LEN {
        return Err(format!(
            "serialized state of {} bytes is shorter than the {STATE_HEADER_LEN}-byte header",
            bytes.len()
        ));
    }
    if bytes[0..8] != STATE_MAGIC {
        return Err("not a serialized FMU state of this exporter (wrong magic bytes)".to_owned());
    }
    let version = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    if version != STATE_FORMAT_VERSION {
        return Err(format!(
            "serialized state has format version {version}; this FMU reads version {STATE_FORMAT_VERSION}"
        ));
    }
    let state_guid = String::from_utf8_lossy(&bytes[12..48]);
    if state_guid != guid {
        return Err(format!(
            "serialized state belongs to GUID {state_guid}, this FMU is {guid}"
        ));
    }
    let mut length = [0u8; 8];
    length.copy_from_slice(&bytes[48..56]);
    let payload_len = u64::from_le_bytes(length);
    let expected = (STATE_HEADER_LEN as u64).checked_add(payload_len);
    if expected != Some(bytes.len() as u64) {
        return Err(format!(
            "serialized state size {} does not match its header ({STATE_HEADER_LEN} + {payload_len} bytes)",
            bytes.len()
        ));
    }
    let payload = &bytes[STATE_HEADER_LEN..];
    if Sha256::digest(payload)[..8] != bytes[56..64] {
        return Err("serialized state is corrupted (checksum mismatch)".to_owned());
    }
    // The payload is the glue's part, then the model's (postcard writes a struct's fields in
    // order), decoded one after the other so that a refusal says which part it is in.
    let (glue, model_bytes) = postcard::take_from_bytes::<GlueState>(payload)
        .map_err(|e| undecodable(e, "the glue's part", "an impossible state-machine phase"))?;
    let (model, rest) = postcard::take_from_bytes::<M>(model_bytes).map_err(|e| {
        let refused = "a value the model refuses (outside its checks, or an unknown code)";
        undecodable(e, "the model's part", refused)
    })?;
    if !rest.is_empty() {
        return Err(format!(
            "serialized state has {} undecoded trailing bytes",
            rest.len()
        ));
    }
    Ok(Snapshot { glue, model })
}

/// The refusal of a part postcard cannot decode. Its custom error, raised where the type's own
/// check fails (an enumeration code out of range, a validating conversion), carries no text, so
/// the message says what it means there: `refused`.
fn undecodable(error: postcard::Error, part: &str, refused: &str) -> String {
    match error {
        postcard::Error::SerdeDeCustom => {
            format!("serialized state cannot be decoded: {part} holds {refused}")
        }
        other => format!("serialized state cannot be decoded: {part}: {other}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GUID: &str = "01234567-89ab-8def-8123-456789abcdef";

    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    struct Model {
        values: Vec<f64>,
        label: String,
        count: i32,
    }

    fn snapshot() -> Snapshot<Model> {
        Snapshot {
            glue: GlueState {
                time: 0.1 + 0.2,
                stop_time: Some(10.0),
                ..GlueState::instantiated()
            },
            model: Model {
                values: vec![
                    f64::from_bits(0x7ff8_0000_dead_beef),
                    -0.0,
                    f64::MIN_POSITIVE / 3.0,
                    f64::INFINITY,
                ],
                label: "Größe".into(),
                count: -7,
            },
        }
    }

    #[test]
    fn round_trip_is_bit_exact() {
        let original = snapshot();
        let bytes = serialize_snapshot(&original, GUID).unwrap();
        let back: Snapshot<Model> = deserialize_snapshot(&bytes, GUID).unwrap();
        let bits = |m: &Model| m.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back.model), bits(&original.model));
        assert_eq!(back.glue.time.to_bits(), original.glue.time.to_bits());
        assert_eq!(back.model.label, original.model.label);
        assert_eq!(serialize_snapshot(&back, GUID).unwrap(), bytes);
    }

    proptest::proptest! {
        #[test]
        fn any_f64_bit_pattern_round_trips(bits in proptest::collection::vec(proptest::num::u64::ANY, 0..64),
                                           time_bits in proptest::num::u64::ANY) {
            let original = Snapshot {
                glue: GlueState { time: f64::from_bits(time_bits), ..GlueState::instantiated() },
                model: Model { values: bits.iter().map(|b| f64::from_bits(*b)).collect(), label: String::new(), count: 0 },
            };
            let bytes = serialize_snapshot(&original, GUID).unwrap();
            let back: Snapshot<Model> = deserialize_snapshot(&bytes, GUID).unwrap();
            let back_bits: Vec<u64> = back.model.values.iter().map(|v| v.to_bits()).collect();
            proptest::prop_assert_eq!(back_bits, bits);
            proptest::prop_assert_eq!(back.glue.time.to_bits(), time_bits);
        }
    }

    #[test]
    fn wrong_blobs_are_rejected() {
        let bytes = serialize_snapshot(&snapshot(), GUID).unwrap();
        let check = |b: &[u8], needle: &str| {
            let err = deserialize_snapshot::<Model>(b, GUID).unwrap_err();
            assert!(err.contains(needle), "{err}");
        };
        check(&bytes[..10], "shorter");
        let mut magic = bytes.clone();
        magic[0] = b'X';
        check(&magic, "magic");
        let mut version = bytes.clone();
        version[8] = 1;
        check(
            &version,
            "serialized state has format version 1; this FMU reads version 2",
        );
        let other = deserialize_snapshot::<Model>(&bytes, "ffffffff-89ab-8def-8123-456789abcdef")
            .unwrap_err();
        assert!(other.contains("GUID"), "{other}");
        check(&bytes[..bytes.len() - 1], "size");
        let mut longer = bytes.clone();
        longer.push(0);
        check(&longer, "size");
        let mut corrupt = bytes.clone();
        let last = corrupt.len() - 1;
        corrupt[last] ^= 0x55;
        check(&corrupt, "checksum");
    }

    /// A blob with `payload`, its header and checksum made as `serialize_snapshot` makes them.
    fn resealed(mut bytes: Vec<u8>, edit: impl FnOnce(&mut Vec<u8>)) -> Vec<u8> {
        let mut payload = bytes.split_off(STATE_HEADER_LEN);
        edit(&mut payload);
        bytes[48..56].copy_from_slice(&(payload.len() as u64).to_le_bytes());
        bytes[56..64].copy_from_slice(&Sha256::digest(&payload)[..8]);
        bytes.extend_from_slice(&payload);
        bytes
    }

    #[test]
    fn a_well_sealed_but_impossible_payload_names_its_part() {
        let bytes = serialize_snapshot(&snapshot(), GUID).unwrap();
        let refusal = |b: &[u8]| deserialize_snapshot::<Model>(b, GUID).unwrap_err();
        // The payload starts with the phase's code (one byte while it is below 128).
        let phase_99 = resealed(bytes.clone(), |p| p[0] = 99);
        let message = refusal(&phase_99);
        assert!(
            message.contains("the glue's part holds an impossible state-machine phase"),
            "{message}"
        );
        let cut = resealed(bytes.clone(), |p| p.truncate(p.len() - 1));
        let message = refusal(&cut);
        assert!(message.contains("the model's part: "), "{message}");
        let longer = resealed(bytes, |p| p.push(0));
        assert!(refusal(&longer).contains("1 undecoded trailing bytes"));
    }
}
