//! Checkpoints: the whole state of a run (or of a [`crate::case::Prepared`] model stepped from
//! Python) as one file, so that a resumed run is bit for bit the run that was never stopped.
//!
//! Layout (all integers little-endian):
//!
//! | bytes | what |
//! |---|---|
//! | 8 | magic `EXDEMCKP` |
//! | 4 | format version ([`FORMAT_VERSION`]) |
//! | 2 + n | the exdem version that wrote it (length, UTF-8) |
//! | 8 | payload length |
//! | 32 | SHA-256 of the payload |
//! | … | payload: the state in postcard (serde) encoding |
//!
//! A checkpoint is read only by the exdem version that wrote it: the payload is the engine's own
//! data structures, which change between versions. What the state holds is every serialisable
//! field of the model, the laws, the boundaries and the integrator (nothing is rebuilt from the
//! case, so a resumed run depends on no file but the checkpoint).

use serde::de::DeserializeOwned;
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::path::Path;

use crate::error::{Error, Result};

pub const MAGIC: &[u8; 8] = b"EXDEMCKP";
/// Bumped whenever the layout of the header changes.
pub const FORMAT_VERSION: u32 = 1;
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// `value` as checkpoint bytes, header included.
pub fn encode<T: Serialize>(value: &T) -> Result<Vec<u8>> {
    let payload = postcard::to_stdvec(value).map_err(|e| Error::Io(format!("checkpoint could not be encoded: {e}")))?;
    let mut out = Vec::with_capacity(payload.len() + 64);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(VERSION.len() as u16).to_le_bytes());
    out.extend_from_slice(VERSION.as_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&Sha256::digest(&payload));
    out.extend_from_slice(&payload);
    Ok(out)
}

/// The value in checkpoint bytes `bytes`; `name` (a path, or "state") names them in messages.
/// Another version's checkpoint, or a truncated or corrupt one, is an input error.
pub fn decode<T: DeserializeOwned>(bytes: &[u8], name: &str) -> Result<T> {
    // The path in full (a cut one would not say which file), on one line.
    let refuse = |rule: String| Error::Input { field: "checkpoint".into(), value: crate::error::escape_controls(name), rule };
    let corrupt = |why: String| refuse(format!("truncated or corrupt ({why})"));
    let mut at = 0usize;
    let mut take = |n: usize, what: &str| -> Result<&[u8]> {
        let part = bytes.get(at..at + n).ok_or_else(|| corrupt(format!("{} bytes end inside the {what}", bytes.len())))?;
        at += n;
        Ok(part)
    };
    if take(8, "header")? != MAGIC {
        return Err(refuse("not an exdem checkpoint (it does not start with EXDEMCKP)".into()));
    }
    let format = u32::from_le_bytes(take(4, "header")?.try_into().expect("4 bytes"));
    let length = u16::from_le_bytes(take(2, "header")?.try_into().expect("2 bytes")) as usize;
    let version = String::from_utf8_lossy(take(length, "header")?).into_owned();
    if version != VERSION || format != FORMAT_VERSION {
        return Err(refuse(format!(
            "written by exdem {} (format {format}), this is exdem {VERSION} (format {FORMAT_VERSION}); a checkpoint is read only by the version that wrote it: rerun the case",
            crate::error::escape_controls(&version)
        )));
    }
    let length = u64::from_le_bytes(take(8, "header")?.try_into().expect("8 bytes"));
    let digest: [u8; 32] = take(32, "header")?.try_into().expect("32 bytes");
    let payload = &bytes[at..];
    if (payload.len() as u64) != length {
        return Err(corrupt(format!("the header gives {length} bytes of state, the file holds {}", payload.len())));
    }
    if Sha256::digest(payload)[..] != digest[..] {
        return Err(corrupt("its SHA-256 checksum does not match".into()));
    }
    let (value, rest) = postcard::take_from_bytes(payload).map_err(|e| corrupt(format!("the state does not decode: {e}")))?;
    if !rest.is_empty() {
        return Err(corrupt(format!("{} bytes after the state", rest.len())));
    }
    Ok(value)
}

/// Write `value` to `path` atomically: a temporary file in the same folder, synced, renamed
/// over `path`, the folder synced. A crash leaves the previous checkpoint or the new one whole.
pub fn save<T: Serialize>(value: &T, path: &Path) -> Result<usize> {
    let bytes = encode(value)?;
    crate::output::write_atomic(path, &bytes).map_err(|e| Error::Io(format!("{}: {e}", path.display())))?;
    Ok(bytes.len())
}

/// Read a checkpoint written by [`save`].
pub fn load<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let bytes = std::fs::read(path).map_err(|e| Error::Io(format!("{}: {e}", path.display())))?;
    decode(&bytes, &path.display().to_string())
}

/// serde of a `OnceLock<f64>` (a cached value: stored, so that a restored law reports the very
/// value it had, not one recomputed from a state that has moved on since it was cached).
pub mod once {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};
    use std::sync::OnceLock;

    pub fn serialize<S: Serializer>(v: &OnceLock<f64>, s: S) -> Result<S::Ok, S::Error> {
        v.get().copied().serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<OnceLock<f64>, D::Error> {
        let cell = OnceLock::new();
        if let Some(v) = Option::<f64>::deserialize(d)? {
            let _ = cell.set(v);
        }
        Ok(cell)
    }
}

/// serde of JSON values as their text (the binary format cannot carry self-describing values).
pub mod json_text {
    use serde::de::Error as _;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(v: &Vec<serde_json::Value>, s: S) -> Result<S::Ok, S::Error> {
        v.iter().map(|x| x.to_string()).collect::<Vec<_>>().serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<serde_json::Value>, D::Error> {
        Vec::<String>::deserialize(d)?.iter().map(|t| serde_json::from_str(t).map_err(D::Error::custom)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Serialize, serde::Deserialize, PartialEq, Debug)]
    struct State {
        x: Vec<f64>,
        name: String,
    }

    fn state() -> State {
        State { x: vec![1.0, f64::NAN, -0.0, 1e-310, f64::INFINITY], name: "α".into() }
    }

    fn same(a: &State, b: &State) -> bool {
        a.name == b.name && a.x.iter().zip(&b.x).all(|(p, q)| p.to_bits() == q.to_bits())
    }

    #[test]
    fn a_state_comes_back_bit_for_bit() {
        let bytes = encode(&state()).unwrap();
        assert_eq!(&bytes[..8], MAGIC);
        let back: State = decode(&bytes, "t").unwrap();
        assert!(same(&back, &state()), "{back:?}");
    }

    #[test]
    fn truncated_corrupt_and_foreign_checkpoints_are_refused() {
        let bytes = encode(&state()).unwrap();
        for cut in [0, 5, 20, bytes.len() - 1] {
            let err = decode::<State>(&bytes[..cut], "c.bin").unwrap_err().to_string();
            assert!(err.starts_with("checkpoint = c.bin: truncated or corrupt"), "{cut}: {err}");
        }
        let mut flipped = bytes.clone();
        *flipped.last_mut().unwrap() ^= 1;
        let err = decode::<State>(&flipped, "c.bin").unwrap_err().to_string();
        assert!(err.contains("truncated or corrupt (its SHA-256 checksum does not match)"), "{err}");
        // Another version: the same layout with 0.0.1 in the version field.
        let mut other = bytes[..12].to_vec();
        other.extend_from_slice(&5u16.to_le_bytes());
        other.extend_from_slice(b"0.0.1");
        other.extend_from_slice(&bytes[14 + VERSION.len()..]);
        let err = decode::<State>(&other, "c.bin").unwrap_err().to_string();
        assert!(err.starts_with(&format!("checkpoint = c.bin: written by exdem 0.0.1 (format 1), this is exdem {VERSION} (format 1)")), "{err}");
        let err = decode::<State>(b"PK\x03\x04 something else", "c.bin").unwrap_err().to_string();
        assert!(err.contains("not an exdem checkpoint"), "{err}");
    }

    #[test]
    fn save_replaces_the_file_whole() {
        let dir = std::env::temp_dir().join(format!("exdem-ckpt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("checkpoint.bin");
        save(&State { x: vec![0.0; 1000], name: "old".into() }, &path).unwrap();
        let n = save(&state(), &path).unwrap();
        assert_eq!(std::fs::metadata(&path).unwrap().len() as usize, n);
        assert!(same(&load::<State>(&path).unwrap(), &state()));
        // No temporary file is left beside it.
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
