//! Result files for exdem: ParaView frames (.vtp), their time series (.pvd) and CSV histories.
//!
//! Frames use VTK XML with inline base64 binary arrays (UInt64 headers), so every f64,
//! NaN and infinity included, reaches ParaView with exactly the bits the engine computed.

use std::collections::HashSet;
use std::fmt::Write as _;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

fn invalid_input(message: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, message)
}

/// Write bytes to `path` so that an interrupted run never leaves a half-written file:
/// write to a temporary file in the same directory, flush + sync, then rename over the target.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    // Process id plus a counter keeps concurrent writers (threads or runs) off each other's temp files.
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let file_name = path
        .file_name()
        .ok_or_else(|| invalid_input(format!("{} does not name a file", path.display())))?;
    // rename is only atomic within one file system, so the temp file lives beside the target.
    let dir = match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent,
        _ => Path::new("."),
    };
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(file_name);
    tmp_name.push(format!(
        ".{}.{}.tmp",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let tmp = dir.join(tmp_name);

    // create_new: never truncate a file this call did not create.
    let mut file = OpenOptions::new().write(true).create_new(true).open(&tmp)?;
    let written = file
        .write_all(bytes)
        // File has no user-space buffer; sync_all is what gets the bytes to disk before the rename.
        .and_then(|()| file.sync_all())
        .and_then(|()| {
            drop(file);
            fs::rename(&tmp, path)
        });
    if written.is_err() {
        let _ = fs::remove_file(&tmp);
        return written;
    }
    sync_dir(dir)
}

/// The file a temporary file of [`write_atomic`] was to become (`.NAME.PID.COUNT.tmp` → NAME):
/// one left behind is a killed writer's, whose target the next run writes again.
pub fn atomic_temp_target(name: &str) -> Option<&str> {
    let inner = name.strip_prefix('.')?.strip_suffix(".tmp")?;
    let (rest, count) = inner.rsplit_once('.')?;
    let (target, pid) = rest.rsplit_once('.')?;
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    (digits(pid) && digits(count) && !target.is_empty()).then_some(target)
}

/// Write `bytes` over the regular file at `path` in its own blocks (no new file, so it works on a
/// full disk when the file is at least as long), then cut it to `bytes`. Not atomic: the fallback
/// when [`write_atomic`] cannot create its temporary file. A link at `path` is not followed.
pub fn overwrite_in_place(path: &Path, bytes: &[u8]) -> io::Result<()> {
    if !fs::symlink_metadata(path)?.file_type().is_file() {
        return Err(invalid_input(format!("{} is not a regular file", path.display())));
    }
    let mut file = OpenOptions::new().write(true).open(path)?;
    file.write_all(bytes)?;
    file.set_len(bytes.len() as u64)?;
    file.sync_all()
}

/// Unlink `path` if it is anything but a directory (a missing path is fine); a directory
/// there is an error, as a file cannot replace it.
pub fn remove_file_or_link(path: &Path) -> io::Result<()> {
    match fs::symlink_metadata(path) {
        Ok(meta) if meta.is_dir() => Err(io::Error::new(
            io::ErrorKind::AlreadyExists,
            format!("{} is a directory, not a file exdem can write", path.display()),
        )),
        Ok(_) => fs::remove_file(path),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(e),
    }
}

/// Makes the rename itself durable, not only the file contents.
#[cfg(unix)]
fn sync_dir(dir: &Path) -> io::Result<()> {
    File::open(dir)?.sync_all()
}

/// Directories cannot be opened for syncing here; the rename is still atomic.
#[cfg(not(unix))]
fn sync_dir(_dir: &Path) -> io::Result<()> {
    Ok(())
}

/// One frame of a disc assembly for ParaView, as VTK XML PolyData (.vtp).
/// Points are the element centres; the model's (x, z) is written as VTK (x, y, 0) so ParaView's
/// default 2-D view shows it upright.
///
/// Field names must be unique within `point_data` and within `line_data`.
/// VTK cell data spans every cell, vertex cells first, so each `line_data` array is written
/// with one leading filler per point: NaN for float fields (VTK leaves NaN out of colour
/// ranges), −1 for `Int` fields (no line code). Line `i`'s value is therefore cell `points.len() + i`.
#[derive(Clone, Debug)]
pub struct Frame<'a> {
    pub points: &'a [[f64; 2]],
    pub point_data: Vec<(&'a str, Field<'a>)>,
    /// Links/contacts as line cells between point indices.
    pub lines: &'a [[u32; 2]],
    pub line_data: Vec<(&'a str, Field<'a>)>,
}

/// Per-point or per-line values.
#[derive(Clone, Copy, Debug)]
pub enum Field<'a> {
    Scalar(&'a [f64]),
    /// Model (x, z) components, written as VTK (x, y, 0) like the points.
    Vector(&'a [[f64; 2]]),
    Int(&'a [i32]),
}

impl Field<'_> {
    fn len(&self) -> usize {
        match self {
            Field::Scalar(values) => values.len(),
            Field::Vector(values) => values.len(),
            Field::Int(values) => values.len(),
        }
    }
}

/// Serialise and write atomically. Points are written as Verts cells too (one vertex per point)
/// so they render and glyph in ParaView; lines as Lines cells.
///
/// A field whose length does not match points / lines, a duplicate or unwritable field name,
/// or a line naming a point that does not exist gives `InvalidInput` and writes nothing.
/// Non-finite values are not an error: the binary encoding carries NaN and infinities exactly
/// and VTK reads them back as such.
pub fn write_vtp(path: &Path, frame: &Frame) -> io::Result<()> {
    write_atomic(path, vtp_document(frame)?.as_bytes())
}

fn vtp_document(frame: &Frame) -> io::Result<String> {
    let n_points = frame.points.len();
    let n_lines = frame.lines.len();
    check_fields("point", &frame.point_data, n_points)?;
    check_fields("line", &frame.line_data, n_lines)?;
    for (i, line) in frame.lines.iter().enumerate() {
        if let Some(&end) = line.iter().find(|&&end| end as usize >= n_points) {
            return Err(invalid_input(format!(
                "line {i} refers to point {end} but the frame has {n_points} points"
            )));
        }
    }

    let mut xml = String::new();
    xml.push_str("<?xml version=\"1.0\"?>\n");
    xml.push_str(
        "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n",
    );
    xml.push_str("  <PolyData>\n");
    let _ = writeln!(
        xml,
        "    <Piece NumberOfPoints=\"{n_points}\" NumberOfVerts=\"{n_points}\" \
         NumberOfLines=\"{n_lines}\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
    );

    xml.push_str("      <PointData>\n");
    for (name, field) in &frame.point_data {
        field_array(&mut xml, name, field, 0);
    }
    xml.push_str("      </PointData>\n");

    xml.push_str("      <CellData>\n");
    for (name, field) in &frame.line_data {
        field_array(&mut xml, name, field, n_points);
    }
    xml.push_str("      </CellData>\n");

    xml.push_str("      <Points>\n");
    let coordinates = frame.points.iter().flat_map(|&[x, z]| [x, z, 0.0]);
    data_array(&mut xml, "Float64", "Points", 3, &f64_bytes(coordinates));
    xml.push_str("      </Points>\n");

    xml.push_str("      <Verts>\n");
    let vertex_ids = (0..n_points as i64).collect::<Vec<_>>();
    data_array(
        &mut xml,
        "Int64",
        "connectivity",
        1,
        &i64_bytes(vertex_ids.iter().copied()),
    );
    data_array(
        &mut xml,
        "Int64",
        "offsets",
        1,
        &i64_bytes(vertex_ids.iter().map(|id| id + 1)),
    );
    xml.push_str("      </Verts>\n");

    xml.push_str("      <Lines>\n");
    let ends = frame.lines.iter().flatten().map(|&end| i64::from(end));
    data_array(&mut xml, "Int64", "connectivity", 1, &i64_bytes(ends));
    let offsets = (1..=n_lines as i64).map(|line| 2 * line);
    data_array(&mut xml, "Int64", "offsets", 1, &i64_bytes(offsets));
    xml.push_str("      </Lines>\n");

    xml.push_str("    </Piece>\n");
    xml.push_str("  </PolyData>\n");
    xml.push_str("</VTKFile>\n");
    Ok(xml)
}

fn check_fields(kind: &str, fields: &[(&str, Field)], expected: usize) -> io::Result<()> {
    let mut seen = HashSet::new();
    for (name, field) in fields {
        check_xml_text(&format!("{kind} field name {name:?}"), name)?;
        if !seen.insert(*name) {
            return Err(invalid_input(format!(
                "{kind} field `{name}` is given twice"
            )));
        }
        if field.len() != expected {
            return Err(invalid_input(format!(
                "{kind} field `{name}` has {} values but the frame has {expected} {kind}s",
                field.len()
            )));
        }
    }
    Ok(())
}

/// XML 1.0 cannot carry most control characters even escaped, and attribute normalisation
/// would turn tabs and newlines into spaces; an empty name is useless in ParaView.
fn check_xml_text(what: &str, text: &str) -> io::Result<()> {
    if text.is_empty() {
        return Err(invalid_input(format!("{what} is empty")));
    }
    if text.chars().any(char::is_control) {
        return Err(invalid_input(format!(
            "{what} contains a control character"
        )));
    }
    Ok(())
}

/// `leading_fill` filler values come before the field's own (see [`Frame`]).
fn field_array(xml: &mut String, name: &str, field: &Field, leading_fill: usize) {
    match field {
        Field::Scalar(values) => {
            let all = std::iter::repeat_n(f64::NAN, leading_fill).chain(values.iter().copied());
            data_array(xml, "Float64", name, 1, &f64_bytes(all));
        }
        Field::Vector(values) => {
            let all = std::iter::repeat_n([f64::NAN; 2], leading_fill)
                .chain(values.iter().copied())
                .flat_map(|[x, z]| [x, z, 0.0]);
            data_array(xml, "Float64", name, 3, &f64_bytes(all));
        }
        Field::Int(values) => {
            // −1 on the vertex cells: no code of a line field (link kind 0, contact 1, …) is −1.
            let all = std::iter::repeat_n(-1, leading_fill).chain(values.iter().copied());
            let bytes = all.flat_map(i32::to_le_bytes).collect::<Vec<_>>();
            data_array(xml, "Int32", name, 1, &bytes);
        }
    }
}

fn f64_bytes(values: impl Iterator<Item = f64>) -> Vec<u8> {
    values.flat_map(f64::to_le_bytes).collect()
}

fn i64_bytes(values: impl Iterator<Item = i64>) -> Vec<u8> {
    values.flat_map(i64::to_le_bytes).collect()
}

/// `payload` is little-endian array data; VTK's uncompressed binary layout is one base64
/// stream of a UInt64 byte count followed by the data.
fn data_array(xml: &mut String, vtk_type: &str, name: &str, components: usize, payload: &[u8]) {
    let _ = write!(
        xml,
        "        <DataArray type=\"{vtk_type}\" Name=\"{}\" NumberOfComponents=\"{components}\" format=\"binary\">",
        xml_escaped(name)
    );
    let mut block = Vec::with_capacity(8 + payload.len());
    block.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    block.extend_from_slice(payload);
    base64_into(xml, &block);
    xml.push_str("</DataArray>\n");
}

fn base64_into(out: &mut String, bytes: &[u8]) {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    out.reserve(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let byte = |i: usize| u32::from(chunk.get(i).copied().unwrap_or(0));
        let group = byte(0) << 16 | byte(1) << 8 | byte(2);
        for (i, shift) in [18, 12, 6, 0].into_iter().enumerate() {
            // A chunk of k bytes yields k + 1 significant characters; '=' pads the rest.
            if i <= chunk.len() {
                out.push(char::from(ALPHABET[(group >> shift & 63) as usize]));
            } else {
                out.push('=');
            }
        }
    }
}

fn xml_escaped(text: &str) -> String {
    let mut escaped = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => escaped.push_str("&amp;"),
            '<' => escaped.push_str("&lt;"),
            '>' => escaped.push_str("&gt;"),
            '"' => escaped.push_str("&quot;"),
            '\'' => escaped.push_str("&apos;"),
            _ => escaped.push(c),
        }
    }
    escaped
}

/// Shortest text that parses back to the same f64; plain notation for everyday magnitudes,
/// exponent notation where plain would be long runs of zeros.
fn format_f64(value: f64) -> String {
    let magnitude = value.abs();
    if magnitude == 0.0 || !value.is_finite() || (1e-5..1e16).contains(&magnitude) {
        format!("{value}")
    } else {
        format!("{value:e}")
    }
}

/// A ParaView time series (.pvd) that is rewritten atomically after every added frame, so it
/// is always valid and lists every frame written so far.
#[derive(Debug)]
pub struct PvdSeries {
    path: PathBuf,
    entries: Vec<(f64, String)>,
}

impl PvdSeries {
    /// Writes nothing until the first [`PvdSeries::add`].
    pub fn new(pvd_path: &Path) -> PvdSeries {
        PvdSeries {
            path: pvd_path.to_path_buf(),
            entries: Vec::new(),
        }
    }

    /// A series that already lists `entries` (a resumed run's frames so far); writes nothing
    /// until the next [`PvdSeries::add`].
    pub fn with_entries(pvd_path: &Path, entries: Vec<(f64, String)>) -> PvdSeries {
        PvdSeries { path: pvd_path.to_path_buf(), entries }
    }

    /// The frames listed so far: (time, file).
    pub fn entries(&self) -> &[(f64, String)] {
        &self.entries
    }

    /// `file` is relative to the pvd's folder.
    ///
    /// A non-finite time or an unwritable file name gives `InvalidInput` and adds nothing.
    /// If only the write fails the entry is kept, so the next successful add lists it too.
    pub fn add(&mut self, time: f64, file: &str) -> io::Result<()> {
        if !time.is_finite() {
            return Err(invalid_input(format!(
                "time {time} of {file:?} is not finite"
            )));
        }
        check_xml_text("pvd file name", file)?;
        self.entries.push((time, file.to_owned()));

        let mut xml = String::new();
        xml.push_str("<?xml version=\"1.0\"?>\n");
        xml.push_str("<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n");
        xml.push_str("  <Collection>\n");
        for (time, file) in &self.entries {
            let _ = writeln!(
                xml,
                "    <DataSet timestep=\"{}\" group=\"\" part=\"0\" file=\"{}\"/>",
                format_f64(*time),
                xml_escaped(file)
            );
        }
        xml.push_str("  </Collection>\n");
        xml.push_str("</VTKFile>\n");
        write_atomic(&self.path, xml.as_bytes())
    }
}

/// A CSV history written row by row; every row is flushed to the OS when written, so an
/// interrupted run keeps every row computed so far. Values are written as the shortest text
/// that parses back to the identical f64 (`NaN`, `inf` and `-inf` for non-finite values).
#[derive(Debug)]
pub struct CsvHistory {
    out: BufWriter<File>,
    columns: usize,
    /// Bytes written so far, header included: the length a checkpoint records.
    written: u64,
}

impl CsvHistory {
    /// Creates `path` afresh and writes the header row. Whatever is already there (a file, a
    /// symbolic link, a hard link to someone else's file) is unlinked first, never written
    /// through; the new file is created exclusively, so a link put back in between is an error.
    pub fn create(path: &Path, header: &[&str]) -> io::Result<CsvHistory> {
        if header.is_empty() {
            return Err(invalid_input(format!(
                "CSV header for {} has no columns",
                path.display()
            )));
        }
        remove_file_or_link(path)?;
        let file = OpenOptions::new().write(true).create_new(true).open(path)?;
        let mut out = BufWriter::new(file);
        let text = header.iter().map(|name| csv_quoted(name)).collect::<Vec<_>>().join(",") + "\n";
        out.write_all(text.as_bytes())?;
        out.flush()?;
        Ok(CsvHistory {
            out,
            columns: header.len(),
            written: text.len() as u64,
        })
    }

    /// Reopens a history that a checkpoint left at `length` bytes, for appending: the rows
    /// written after the checkpoint (by a run that was then killed) are cut off, so they are not
    /// written twice. A link is refused, never written through; so is a file shorter than `length`.
    pub fn resume(path: &Path, columns: usize, length: u64) -> io::Result<CsvHistory> {
        let meta = fs::symlink_metadata(path)?;
        if !meta.file_type().is_file() {
            return Err(invalid_input(format!("{} is not a regular file", path.display())));
        }
        if meta.len() < length {
            return Err(invalid_input(format!(
                "{} holds {} bytes, fewer than the {length} it had at the checkpoint: it was changed since",
                path.display(),
                meta.len()
            )));
        }
        let file = OpenOptions::new().write(true).open(path)?;
        file.set_len(length)?;
        let mut out = BufWriter::new(file);
        io::Seek::seek(&mut out, io::SeekFrom::End(0))?;
        Ok(CsvHistory { out, columns, written: length })
    }

    /// Bytes written so far, header included.
    pub fn len(&self) -> u64 {
        self.written
    }

    /// Whether nothing, not even the header, has been written (never, once created).
    pub fn is_empty(&self) -> bool {
        self.written == 0
    }

    /// Flush and sync to disk: a checkpoint that records [`Self::len`] is written after this.
    pub fn sync(&mut self) -> io::Result<()> {
        self.out.flush()?;
        self.out.get_ref().sync_data()
    }

    /// `values` must have one entry per header column (`InvalidInput` otherwise).
    pub fn row(&mut self, values: &[f64]) -> io::Result<()> {
        if values.len() != self.columns {
            return Err(invalid_input(format!(
                "CSV row has {} values but the header has {} columns",
                values.len(),
                self.columns
            )));
        }
        let mut text = String::new();
        for (i, value) in values.iter().enumerate() {
            if i > 0 {
                text.push(',');
            }
            text.push_str(&format_f64(*value));
        }
        text.push('\n');
        self.out.write_all(text.as_bytes())?;
        self.written += text.len() as u64;
        self.out.flush()
    }
}

/// RFC 4180 quoting, only where a name would otherwise split or break the header.
fn csv_quoted(name: &str) -> String {
    if name.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", name.replace('"', "\"\""))
    } else {
        name.to_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_temporary_file_names_its_target() {
        assert_eq!(atomic_temp_target(".frame_00007.vtp.16628.17.tmp"), Some("frame_00007.vtp"));
        assert_eq!(atomic_temp_target(".summary.json.1.0.tmp"), Some("summary.json"));
        for other in ["frame_00007.vtp", ".frame.vtp.x.1.tmp", ".frame.vtp.1.tmp", "..1.2.tmp", ".a.1.2.tmp.bak"] {
            assert_eq!(atomic_temp_target(other), None, "{other}");
        }
    }

    fn scratch_dir(test: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("output_scratch_{}_{test}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn dir_entries(dir: &Path) -> Vec<String> {
        let mut names = fs::read_dir(dir)
            .unwrap()
            .map(|entry| entry.unwrap().file_name().into_string().unwrap())
            .collect::<Vec<_>>();
        names.sort();
        names
    }

    fn base64_decoded(text: &str) -> Vec<u8> {
        let sextet = |c: u8| match c {
            b'A'..=b'Z' => u32::from(c - b'A'),
            b'a'..=b'z' => u32::from(c - b'a') + 26,
            b'0'..=b'9' => u32::from(c - b'0') + 52,
            b'+' => 62,
            b'/' => 63,
            _ => panic!("not base64: {c}"),
        };
        let text = text.trim().as_bytes();
        assert_eq!(text.len() % 4, 0, "base64 length");
        let mut bytes = Vec::new();
        for group in text.chunks(4) {
            let padding = group.iter().filter(|&&c| c == b'=').count();
            let n = group[..4 - padding]
                .iter()
                .fold(0, |n, &c| n << 6 | sextet(c))
                << (6 * padding);
            bytes.extend_from_slice(&n.to_be_bytes()[1..4 - padding]);
        }
        bytes
    }

    fn attribute<'x>(xml: &'x str, key: &str) -> &'x str {
        let start = xml
            .find(&format!(" {key}=\""))
            .unwrap_or_else(|| panic!("no {key}"))
            + key.len()
            + 3;
        &xml[start..start + xml[start..].find('"').unwrap()]
    }

    /// Payload of the array `name` inside `<section>`, after checking the UInt64 header.
    fn payload(xml: &str, section: &str, name: &str) -> Vec<u8> {
        let start = xml.find(&format!("<{section}>")).unwrap();
        let end = start + xml[start..].find(&format!("</{section}>")).unwrap();
        let section = &xml[start..end];
        let tag = section
            .find(&format!("Name=\"{name}\""))
            .unwrap_or_else(|| panic!("no {name}"));
        let body_start = tag + section[tag..].find('>').unwrap() + 1;
        let body_end = body_start + section[body_start..].find("</DataArray>").unwrap();
        let block = base64_decoded(&section[body_start..body_end]);
        let (header, data) = block.split_at(8);
        assert_eq!(
            u64::from_le_bytes(header.try_into().unwrap()),
            data.len() as u64
        );
        data.to_vec()
    }

    fn f64s(bytes: &[u8]) -> Vec<u64> {
        bytes
            .chunks(8)
            .map(|b| f64::from_le_bytes(b.try_into().unwrap()).to_bits())
            .collect()
    }

    fn i64s(bytes: &[u8]) -> Vec<i64> {
        bytes
            .chunks(8)
            .map(|b| i64::from_le_bytes(b.try_into().unwrap()))
            .collect()
    }

    fn i32s(bytes: &[u8]) -> Vec<i32> {
        bytes
            .chunks(4)
            .map(|b| i32::from_le_bytes(b.try_into().unwrap()))
            .collect()
    }

    fn bits(values: &[f64]) -> Vec<u64> {
        values.iter().map(|v| v.to_bits()).collect()
    }

    #[test]
    fn base64_matches_rfc_4648_vectors() {
        for (raw, encoded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            let mut out = String::new();
            base64_into(&mut out, raw.as_bytes());
            assert_eq!(out, encoded);
            assert_eq!(base64_decoded(&out), raw.as_bytes());
        }
        let all_bytes = (0..=255).collect::<Vec<u8>>();
        let mut out = String::new();
        base64_into(&mut out, &all_bytes);
        assert_eq!(base64_decoded(&out), all_bytes);
    }

    #[test]
    fn write_atomic_replaces_target_and_leaves_no_temp_file() {
        let dir = scratch_dir("atomic");
        let target = dir.join("state.bin");
        write_atomic(&target, b"first").unwrap();
        write_atomic(&target, b"second, longer").unwrap();
        assert_eq!(fs::read(&target).unwrap(), b"second, longer");
        assert_eq!(dir_entries(&dir), ["state.bin"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn write_atomic_into_missing_directory_fails_cleanly() {
        let dir = scratch_dir("atomic_missing");
        let err = write_atomic(&dir.join("absent").join("x.vtp"), b"data").unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::NotFound);
        assert!(dir_entries(&dir).is_empty());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn vtp_round_trips_geometry_cells_and_fields_bit_for_bit() {
        let points = [[0.1, -0.2], [1.0 / 3.0, 2.5e-300], [7.0, 1e17]];
        let radius = [0.01, 0.015, 1.0 / 7.0];
        let velocity = [[1.5, -2.0], [0.0, -0.0], [f64::MIN_POSITIVE, 3.0]];
        let group = [3, -1, i32::MAX];
        let force = [12.5, -1e-9];
        let broken = [0, 1];
        let lines = [[0, 1], [2, 1]];
        let frame = Frame {
            points: &points,
            point_data: vec![
                ("radius", Field::Scalar(&radius)),
                ("velocity", Field::Vector(&velocity)),
                ("group", Field::Int(&group)),
            ],
            lines: &lines,
            line_data: vec![
                ("force", Field::Scalar(&force)),
                ("broken", Field::Int(&broken)),
            ],
        };
        let dir = scratch_dir("vtp_round_trip");
        let path = dir.join("frame.vtp");
        write_vtp(&path, &frame).unwrap();
        let xml = fs::read_to_string(&path).unwrap();

        assert!(
            xml.starts_with("<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\"")
        );
        assert_eq!(attribute(&xml, "byte_order"), "LittleEndian");
        assert_eq!(attribute(&xml, "header_type"), "UInt64");
        assert_eq!(attribute(&xml, "NumberOfPoints"), "3");
        assert_eq!(attribute(&xml, "NumberOfVerts"), "3");
        assert_eq!(attribute(&xml, "NumberOfLines"), "2");

        let coordinates = points
            .iter()
            .flat_map(|&[x, z]| [x, z, 0.0])
            .collect::<Vec<_>>();
        assert_eq!(f64s(&payload(&xml, "Points", "Points")), bits(&coordinates));
        assert_eq!(f64s(&payload(&xml, "PointData", "radius")), bits(&radius));
        let velocity_xyz = velocity
            .iter()
            .flat_map(|&[x, z]| [x, z, 0.0])
            .collect::<Vec<_>>();
        assert_eq!(
            f64s(&payload(&xml, "PointData", "velocity")),
            bits(&velocity_xyz)
        );
        assert_eq!(i32s(&payload(&xml, "PointData", "group")), group);

        // Vertex cells come first in VTK cell data, so line values follow one filler per point.
        let force_cells = [f64::NAN, f64::NAN, f64::NAN, 12.5, -1e-9];
        assert_eq!(
            f64s(&payload(&xml, "CellData", "force")),
            bits(&force_cells)
        );
        assert_eq!(i32s(&payload(&xml, "CellData", "broken")), [-1, -1, -1, 0, 1]);

        assert_eq!(i64s(&payload(&xml, "Verts", "connectivity")), [0, 1, 2]);
        assert_eq!(i64s(&payload(&xml, "Verts", "offsets")), [1, 2, 3]);
        assert_eq!(i64s(&payload(&xml, "Lines", "connectivity")), [0, 1, 2, 1]);
        assert_eq!(i64s(&payload(&xml, "Lines", "offsets")), [2, 4]);
        assert_eq!(dir_entries(&dir), ["frame.vtp"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn vtp_keeps_non_finite_values_exactly() {
        let points = [[f64::NAN, 0.0], [f64::INFINITY, f64::NEG_INFINITY]];
        let energy = [f64::NAN, -f64::INFINITY];
        let frame = Frame {
            points: &points,
            point_data: vec![("energy", Field::Scalar(&energy))],
            lines: &[],
            line_data: vec![],
        };
        let xml = vtp_document(&frame).unwrap();
        assert_eq!(f64s(&payload(&xml, "PointData", "energy")), bits(&energy));
        let coordinates = [f64::NAN, 0.0, 0.0, f64::INFINITY, f64::NEG_INFINITY, 0.0];
        assert_eq!(f64s(&payload(&xml, "Points", "Points")), bits(&coordinates));
    }

    #[test]
    fn vtp_without_lines_or_points_is_still_complete() {
        let no_lines = Frame {
            points: &[[1.0, 2.0]],
            point_data: vec![],
            lines: &[],
            line_data: vec![],
        };
        let xml = vtp_document(&no_lines).unwrap();
        assert_eq!(attribute(&xml, "NumberOfLines"), "0");
        assert!(payload(&xml, "Lines", "connectivity").is_empty());
        assert!(payload(&xml, "Lines", "offsets").is_empty());
        assert_eq!(i64s(&payload(&xml, "Verts", "offsets")), [1]);

        let empty = Frame {
            points: &[],
            point_data: vec![],
            lines: &[],
            line_data: vec![],
        };
        let xml = vtp_document(&empty).unwrap();
        assert_eq!(attribute(&xml, "NumberOfPoints"), "0");
        assert!(payload(&xml, "Points", "Points").is_empty());
        assert!(xml.ends_with("</VTKFile>\n"));
    }

    #[test]
    fn vtp_rejects_bad_frames_by_name_and_writes_nothing() {
        let points = [[0.0, 0.0], [1.0, 0.0]];
        let short = [1.0];
        let lines = [[0, 1]];
        let dir = scratch_dir("vtp_errors");
        let path = dir.join("frame.vtp");
        let check = |frame: Frame, expected: &str| {
            let err = write_vtp(&path, &frame).unwrap_err();
            assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
            assert!(
                err.to_string().contains(expected),
                "{err} should mention {expected}"
            );
        };
        let base = Frame {
            points: &points,
            point_data: vec![],
            lines: &lines,
            line_data: vec![],
        };
        check(
            Frame {
                point_data: vec![("radius", Field::Scalar(&short))],
                ..base.clone()
            },
            "`radius`",
        );
        check(
            Frame {
                line_data: vec![("force", Field::Int(&[1, 2]))],
                ..base.clone()
            },
            "`force`",
        );
        check(
            Frame {
                point_data: vec![("id", Field::Int(&[0, 1])), ("id", Field::Int(&[0, 1]))],
                ..base.clone()
            },
            "`id` is given twice",
        );
        check(
            Frame {
                point_data: vec![("", Field::Int(&[0, 1]))],
                ..base.clone()
            },
            "empty",
        );
        check(
            Frame {
                lines: &[[0, 1], [1, 2]],
                ..base.clone()
            },
            "line 1 refers to point 2",
        );
        assert!(dir_entries(&dir).is_empty());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn vtp_escapes_field_names() {
        let frame = Frame {
            points: &[[0.0, 0.0]],
            point_data: vec![("a<b & \"c\"", Field::Scalar(&[2.0]))],
            lines: &[],
            line_data: vec![],
        };
        let xml = vtp_document(&frame).unwrap();
        let escaped = "a&lt;b &amp; &quot;c&quot;";
        assert_eq!(f64s(&payload(&xml, "PointData", escaped)), bits(&[2.0]));
    }

    #[test]
    fn pvd_lists_every_frame_after_each_add() {
        let dir = scratch_dir("pvd");
        let pvd = dir.join("run.pvd");
        let mut series = PvdSeries::new(&pvd);
        assert!(!pvd.exists());
        let times = [0.0, 1e-7, 0.1 + 0.2, 2.5, 1e20];
        for (i, &time) in times.iter().enumerate() {
            series.add(time, &format!("frames/f_{i:04}.vtp")).unwrap();
            let xml = fs::read_to_string(&pvd).unwrap();
            assert!(xml.trim_end().ends_with("</VTKFile>"));
            let listed = xml
                .lines()
                .filter(|line| line.contains("<DataSet "))
                .map(|line| {
                    (
                        attribute(line, "timestep").parse::<f64>().unwrap(),
                        attribute(line, "file"),
                    )
                })
                .collect::<Vec<_>>();
            assert_eq!(listed.len(), i + 1);
            for (j, (time, file)) in listed.iter().enumerate() {
                assert_eq!(time.to_bits(), times[j].to_bits());
                assert_eq!(*file, format!("frames/f_{j:04}.vtp"));
            }
        }
        assert_eq!(dir_entries(&dir), ["run.pvd"]);

        let err = series.add(f64::NAN, "bad.vtp").unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
        let xml = fs::read_to_string(&pvd).unwrap();
        assert_eq!(xml.matches("<DataSet ").count(), times.len());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn csv_rows_read_back_identical_and_are_on_disk_at_once() {
        let dir = scratch_dir("csv");
        let path = dir.join("history.csv");
        let rows = [
            [0.0, 0.1 + 0.2, -0.0, 1.0 / 3.0],
            [1e-300, 5e-324, f64::MAX, -1e16],
            [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 123456.789],
        ];
        let mut history =
            CsvHistory::create(&path, &["time", "energy", "a,b", "say \"hi\""]).unwrap();
        for (i, row) in rows.iter().enumerate() {
            history.row(row).unwrap();
            // Read while the writer is still open: the row must already be on the OS's side.
            let text = fs::read_to_string(&path).unwrap();
            let mut lines = text.lines();
            assert_eq!(lines.next(), Some("time,energy,\"a,b\",\"say \"\"hi\"\"\""));
            let read = lines
                .map(|line| {
                    line.split(',')
                        .map(|v| v.parse::<f64>().unwrap().to_bits())
                        .collect::<Vec<_>>()
                })
                .collect::<Vec<_>>();
            assert_eq!(read.len(), i + 1);
            for (back, written) in read.iter().zip(&rows) {
                assert_eq!(*back, bits(written));
            }
        }
        let err = history.row(&[1.0, 2.0]).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
        assert!(CsvHistory::create(&dir.join("none.csv"), &[]).is_err());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn csv_history_and_atomic_writes_replace_links_and_never_write_through_them() {
        let dir = scratch_dir("links");
        let victim = dir.join("victim.txt");
        fs::write(&victim, b"keep").unwrap();
        std::os::unix::fs::symlink(&victim, dir.join("energy.csv")).unwrap();
        std::os::unix::fs::symlink(&victim, dir.join("summary.json")).unwrap();
        std::os::unix::fs::symlink(dir.join("absent"), dir.join("dangling.csv")).unwrap();
        fs::hard_link(&victim, dir.join("hard.csv")).unwrap();
        for name in ["energy.csv", "dangling.csv", "hard.csv"] {
            CsvHistory::create(&dir.join(name), &["time"]).unwrap().row(&[1.0]).unwrap();
        }
        write_atomic(&dir.join("summary.json"), b"{}").unwrap();
        assert_eq!(fs::read(&victim).unwrap(), b"keep");
        assert!(!dir.join("absent").exists());
        for name in ["energy.csv", "dangling.csv", "hard.csv", "summary.json"] {
            assert!(fs::symlink_metadata(dir.join(name)).unwrap().file_type().is_file(), "{name}");
        }
        assert_eq!(fs::read_to_string(dir.join("hard.csv")).unwrap(), "time\n1\n");
        fs::create_dir(dir.join("taken.csv")).unwrap();
        assert!(CsvHistory::create(&dir.join("taken.csv"), &["time"]).is_err());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn overwrite_in_place_reuses_the_file_and_never_follows_a_link() {
        use std::os::unix::fs::MetadataExt;
        let dir = scratch_dir("in_place");
        let path = dir.join("summary.json");
        write_atomic(&path, format!("{{\"status\": \"running\"}}{}", " ".repeat(100)).as_bytes()).unwrap();
        let inode = fs::metadata(&path).unwrap().ino();
        overwrite_in_place(&path, b"{\"status\": \"failed\"}").unwrap();
        assert_eq!(fs::read_to_string(&path).unwrap(), "{\"status\": \"failed\"}");
        assert_eq!(fs::metadata(&path).unwrap().ino(), inode);
        std::os::unix::fs::symlink(&path, dir.join("link.json")).unwrap();
        assert!(overwrite_in_place(&dir.join("link.json"), b"x").is_err());
        assert!(overwrite_in_place(&dir.join("absent.json"), b"x").is_err());
        assert_eq!(dir_entries(&dir), ["link.json", "summary.json"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn format_f64_is_round_trip_and_compact() {
        assert_eq!(format_f64(0.25), "0.25");
        assert_eq!(format_f64(1e-7), "1e-7");
        assert_eq!(format_f64(1e300), "1e300");
        assert_eq!(format_f64(-0.0), "-0");
        for v in [
            0.1 + 0.2,
            1e-5,
            1e16 - 2.0,
            1e16,
            5e-324,
            f64::MAX,
            -f64::MIN_POSITIVE,
        ] {
            assert_eq!(format_f64(v).parse::<f64>().unwrap().to_bits(), v.to_bits());
        }
    }

    /// The frame that check_vtk.py reads through VTK itself; it rebuilds the same values.
    #[test]
    fn sample_frame_for_external_reader() {
        let n: usize = 50;
        let points = (0..n)
            .map(|i| [i as f64 * 0.1, (i * i) as f64 / 3.0])
            .collect::<Vec<_>>();
        let radius = (0..n).map(|i| 0.5 + i as f64 / 7.0).collect::<Vec<_>>();
        let velocity = (0..n)
            .map(|i| [i as f64 / 9.0, -(i as f64) / 11.0])
            .collect::<Vec<_>>();
        let group = (0..n).map(|i| i as i32 % 4 - 1).collect::<Vec<_>>();
        let mut energy = (0..n).map(|i| (i as f64).sqrt()).collect::<Vec<_>>();
        energy[1] = f64::NAN;
        energy[2] = f64::INFINITY;
        energy[3] = f64::NEG_INFINITY;
        let lines = (0..n as u32 - 1).map(|i| [i, i + 1]).collect::<Vec<_>>();
        let force = (0..lines.len())
            .map(|i| 1.0 / (i as f64 + 3.0))
            .collect::<Vec<_>>();
        let frame = Frame {
            points: &points,
            point_data: vec![
                ("radius", Field::Scalar(&radius)),
                ("velocity", Field::Vector(&velocity)),
                ("group", Field::Int(&group)),
                ("energy", Field::Scalar(&energy)),
            ],
            lines: &lines,
            line_data: vec![("force", Field::Scalar(&force))],
        };
        let dir = scratch_dir("sample");
        let path = std::env::var_os("OUTPUT_SCRATCH_SAMPLE")
            .map(PathBuf::from)
            .unwrap_or_else(|| dir.join("sample.vtp"));
        write_vtp(&path, &frame).unwrap();
        let xml = fs::read_to_string(&path).unwrap();
        assert_eq!(attribute(&xml, "NumberOfPoints"), n.to_string());
        assert_eq!(f64s(&payload(&xml, "PointData", "radius")), bits(&radius));
        fs::remove_dir_all(&dir).unwrap();
    }
}
