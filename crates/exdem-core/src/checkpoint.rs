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

/// The case text as a tree: JSON (a case given as a dict, or with motions resolved) or TOML.
fn case_tree(text: &str) -> Result<serde_json::Value> {
    let tree = if text.trim_start().starts_with('{') { serde_json::from_str(text).map_err(|e| e.to_string()) } else { toml::from_str(text).map_err(|e| e.to_string()) };
    tree.map_err(|e| Error::input("case", "text", format!("does not parse: {}", e.lines().next().unwrap_or(""))))
}

/// Whether a field of a case acts only after its first stage (or not on the model at all), so
/// that a run may start from the gravity state of a case that differs there: the title, the
/// motions' descriptions, stages after the first, frame output, and the time functions of
/// boundary conditions, loads and absorbing inputs (those are compared where the first stage
/// evaluated them, by `run::run_from_state`). History rows must come every as many steps (checked
/// on the prepared models): the state carries the first stage's rows and filter.
fn acts_after_first_stage(path: &[String]) -> bool {
    let p: Vec<&str> = path.iter().map(String::as_str).collect();
    match p.as_slice() {
        ["title"] | ["motions", ..] | ["output", "vtk" | "frame_interval" | "history_interval"] => true,
        ["stage", k, ..] => *k != "0",
        ["bc" | "load", _, "value" | "sine" | "table", ..] => true,
        ["absorbing", _, "input_x" | "input_z", ..] => true,
        _ => false,
    }
}

fn shown(v: Option<&serde_json::Value>) -> String {
    let text = v.map_or_else(|| "(not given)".to_string(), |v| v.to_string());
    if text.chars().count() > 60 {
        format!("{}...", text.chars().take(57).collect::<String>())
    } else {
        text
    }
}

/// The first field in which case `here` differs from case `saved` where it matters before the
/// end of the first stage: (dotted path, saved value, value here); `None` if none does.
pub fn case_difference(saved: &str, here: &str) -> Result<Option<(String, String, String)>> {
    fn walk(a: Option<&serde_json::Value>, b: Option<&serde_json::Value>, path: &mut Vec<String>) -> Option<(String, String, String)> {
        use serde_json::Value;
        if acts_after_first_stage(path) {
            return None;
        }
        let name = |path: &[String]| path.iter().fold(String::new(), |s, p| if p.parse::<usize>().is_ok() { format!("{s}[{p}]") } else if s.is_empty() { p.clone() } else { format!("{s}.{p}") });
        let is_stage = path.len() == 1 && path[0] == "stage";
        let keys: Vec<String> = match (a, b) {
            (Some(Value::Object(x)), Some(Value::Object(y))) => x.keys().chain(y.keys()).cloned().collect::<std::collections::BTreeSet<_>>().into_iter().collect(),
            // Stages after the first may be added or removed.
            (Some(Value::Array(x)), Some(Value::Array(y))) if x.len() == y.len() || is_stage => {
                let n = if is_stage { x.len().min(y.len()).min(1) } else { x.len() };
                (0..n).map(|k| k.to_string()).collect()
            }
            (Some(Value::Number(x)), Some(Value::Number(y))) if x.as_f64() == y.as_f64() => return None,
            _ if a == b => return None,
            _ => return Some((name(path), shown(a), shown(b))),
        };
        fn get<'v>(v: Option<&'v Value>, k: &str) -> Option<&'v Value> {
            match v {
                Some(Value::Object(m)) => m.get(k),
                Some(Value::Array(xs)) => k.parse::<usize>().ok().and_then(|i| xs.get(i)),
                _ => None,
            }
        }
        for k in keys {
            let (x, y) = (get(a, &k), get(b, &k));
            path.push(k);
            let found = walk(x, y, path);
            path.pop();
            if found.is_some() {
                return found;
            }
        }
        None
    }
    let (a, b) = (case_tree(saved)?, case_tree(here)?);
    Ok(walk(Some(&a), Some(&b), &mut Vec::new()))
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
    fn cases_differ_only_where_it_matters_before_the_first_stage_ends() {
        let base = "title = 'a'\n[[material]]\nE = 3.0e8\n[[bc]]\ngroup = 'g'\nkind = 'velocity'\nvalue = 1.0\n[[stage]]\nname = 'gravity'\nduration = 0.3\n[[stage]]\nname = 'shake'\nduration = 2\n";
        let later = base.replace("title = 'a'", "title = 'b'").replace("value = 1.0", "value = 2.0").replace("duration = 2\n", "duration = 5\n[[stage]]\nname = 'tail'\nsteps = 9\n");
        assert_eq!(case_difference(base, &later).unwrap(), None);
        // The same case as JSON, E written as an integer.
        let json = r#"{"title": "c", "material": [{"E": 300000000}], "bc": [{"group": "g", "kind": "velocity"}], "stage": [{"name": "gravity", "duration": 0.3}]}"#;
        assert_eq!(case_difference(base, json).unwrap(), None);
        let d = case_difference(base, &base.replace("E = 3.0e8", "E = 2.0e8")).unwrap();
        assert_eq!(d, Some(("material[0].E".into(), "300000000.0".into(), "200000000.0".into())));
        let d = case_difference(base, &base.replace("duration = 0.3", "duration = 0.4")).unwrap().unwrap();
        assert_eq!(d.0, "stage[0].duration");
        let d = case_difference(base, &base.replace("kind = 'velocity'", "kind = 'acceleration'")).unwrap().unwrap();
        assert_eq!(d.0, "bc[0].kind");
        let d = case_difference(base, &format!("{base}[[sensor]]\nname = 's'\ngroup = 'g'\n")).unwrap().unwrap();
        assert_eq!((d.0.as_str(), d.1.as_str()), ("sensor", "(not given)"));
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
