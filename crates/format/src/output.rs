//! Crash-safe Parquet output: a table is a folder of parts.
//!
//! A Parquet file is readable only once its footer is written, so a single
//! growing file cannot survive a `kill -9`. Each table of a run is therefore
//! a folder (`run.parquet/`, `contacts.parquet/`, `series.parquet/`) holding
//! one complete file per snapshot interval, `part-000042.parquet`, written
//! under a hidden temporary name and renamed into place, so a reader only
//! ever sees whole parts. pyarrow, polars and DuckDB open such a folder by
//! its name (DuckDB with `'run.parquet/*.parquet'`).

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::RecordBatch;
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::schema::types::ColumnPath;
use serde::{Deserialize, Serialize};

/// Columns constant within a part (one value per snapshot, or nearly so),
/// which dictionary encoding shrinks to almost nothing.
const REPEATING: &[&str] = &[
    "step",
    "time",
    "strain",
    "box_x",
    "box_y",
    "box_z",
    "le_offset",
    "shear_rate",
    "window",
    "strain_from",
    "strain_to",
    "snapshots",
];

use crate::error::FormatError;

/// Name of part `index` inside a table folder.
pub fn part_name(index: u64) -> String {
    format!("part-{index:06}.parquet")
}

/// The index of a part file name, if it is one.
pub fn part_index(name: &str) -> Option<u64> {
    name.strip_prefix("part-")?
        .strip_suffix(".parquet")?
        .parse()
        .ok()
}

/// FNV-1a, 64 bits: the checksum of checkpoints and of the parts they
/// count (a guard against damage, not against tampering).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// FNV-1a of the values a table's batches decode to, whatever the codec,
/// encoding, page layout or column order of the file that held them: the
/// columns in the order of their names, each its name, its type and every
/// row's validity and value (numbers and flags as their little-endian
/// bits, text as its bytes and length, in any of Arrow's three text
/// layouts). `None` for a column of a type no run writes.
pub fn values_digest(batches: &[RecordBatch]) -> Option<u64> {
    use arrow_array::{Array, cast::AsArray, types};
    use arrow_schema::DataType as T;
    let mut h = Fnv(0xcbf2_9ce4_8422_2325);
    let Some(first) = batches.first() else {
        return Some(h.0);
    };
    let schema = first.schema();
    let mut names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
    names.sort_unstable();
    for name in names {
        h.bytes(name.as_bytes());
        for b in batches {
            let col = b.column_by_name(name)?;
            // one name for text, whichever layout holds it
            let kind = match col.data_type() {
                T::LargeUtf8 | T::Utf8View => T::Utf8,
                other => other.clone(),
            };
            h.bytes(kind.to_string().as_bytes());
            for k in 0..col.len() {
                let valid = col.is_valid(k);
                h.bytes(&[valid as u8]);
                if !valid {
                    continue;
                }
                // a primitive value as its little-endian bits
                macro_rules! bits {
                    ($t:ty) => {
                        h.bytes(&col.as_primitive::<$t>().value(k).to_le_bytes())
                    };
                }
                match col.data_type() {
                    T::Float64 => bits!(types::Float64Type),
                    T::Float32 => bits!(types::Float32Type),
                    T::Int64 => bits!(types::Int64Type),
                    T::Int32 => bits!(types::Int32Type),
                    T::UInt64 => bits!(types::UInt64Type),
                    T::UInt32 => bits!(types::UInt32Type),
                    T::UInt8 => bits!(types::UInt8Type),
                    T::Boolean => h.bytes(&[col.as_boolean().value(k) as u8]),
                    // text whichever of Arrow's layouts the writer chose
                    T::Utf8 | T::LargeUtf8 | T::Utf8View => {
                        let s = match col.data_type() {
                            T::Utf8 => col.as_string::<i32>().value(k),
                            T::LargeUtf8 => col.as_string::<i64>().value(k),
                            _ => col.as_string_view().value(k),
                        };
                        h.bytes(&(s.len() as u64).to_le_bytes());
                        h.bytes(s.as_bytes());
                    }
                    _ => return None,
                }
            }
        }
    }
    Some(h.0)
}

/// FNV-1a of a file's own key-value metadata (the `cg.` pairs, in the
/// order of their keys), or `None` where it holds none (another program
/// dropped them, as polars and DuckDB do).
pub fn metadata_digest<'a>(pairs: impl IntoIterator<Item = (&'a str, &'a str)>) -> Option<u64> {
    let mut own: Vec<(&str, &str)> = pairs
        .into_iter()
        .filter(|(k, _)| k.starts_with("cg."))
        .collect();
    if own.is_empty() {
        return None;
    }
    own.sort_unstable();
    let mut h = Fnv(0xcbf2_9ce4_8422_2325);
    for (k, v) in own {
        for s in [k, v] {
            h.bytes(&(s.len() as u64).to_le_bytes());
            h.bytes(s.as_bytes());
        }
    }
    Some(h.0)
}

/// FNV-1a fed piece by piece.
struct Fnv(u64);

impl Fnv {
    fn bytes(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

/// A part's length and checksum as written, and the checksum of the values
/// it holds, which the checkpoint records so that any later change to the
/// part (truncation, a flipped bit, a copy of another) is found, while the
/// same values written again by another program (another codec, say) are
/// not taken for damage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct PartDigest {
    /// Length in bytes.
    pub bytes: u64,
    /// FNV-1a of the bytes.
    pub fnv1a: u64,
    /// [`values_digest`] of the batch written (absent in checkpoints
    /// written before it was recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<u64>,
    /// [`metadata_digest`] of the metadata written (absent likewise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub metadata: Option<u64>,
}

impl PartDigest {
    /// The digest of `bytes`.
    pub fn of(bytes: &[u8]) -> Self {
        Self {
            bytes: bytes.len() as u64,
            fnv1a: fnv1a(bytes),
            values: None,
            metadata: None,
        }
    }

    /// Whether `found`, a part's bytes as they are now, are the bytes this
    /// digest recorded.
    pub fn same_bytes(&self, found: &Self) -> bool {
        (self.bytes, self.fnv1a) == (found.bytes, found.fnv1a)
    }

    /// The digest of the file at `path`.
    pub fn of_file(path: &Path) -> Result<Self, FormatError> {
        Ok(Self::of(
            &fs::read(path).map_err(|e| FormatError::io(path, e))?,
        ))
    }
}

/// The digests of each table's parts, by table name, in part order.
pub type Digests = BTreeMap<String, Vec<PartDigest>>;

/// Writes the parts of one table.
#[derive(Debug, Clone)]
pub struct PartWriter {
    dir: PathBuf,
    metadata: Vec<KeyValue>,
}

impl PartWriter {
    /// A writer into folder `dir` (created if missing), stamping every part
    /// with the key-value `metadata`.
    pub fn create(
        dir: impl Into<PathBuf>,
        metadata: Vec<(String, String)>,
    ) -> Result<Self, FormatError> {
        let dir = dir.into();
        crate::atomic::create_dir(&dir)?;
        Ok(Self {
            dir,
            metadata: metadata
                .into_iter()
                .map(|(k, v)| KeyValue::new(k, v))
                .collect(),
        })
    }

    /// The table folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Write part `index` atomically (it appears whole or not at all), and
    /// give its digest.
    pub fn write(&self, index: u64, batch: &RecordBatch) -> Result<PartDigest, FormatError> {
        let path = self.dir.join(part_name(index));
        write_file(&path, batch, &self.metadata)?;
        Ok(PartDigest {
            values: values_digest(std::slice::from_ref(batch)),
            metadata: metadata_digest(
                self.metadata
                    .iter()
                    .map(|kv| (kv.key.as_str(), kv.value.as_deref().unwrap_or(""))),
            ),
            ..PartDigest::of_file(&path)?
        })
    }

    /// Delete parts with index `>= first` (work done after the checkpoint a
    /// run resumes from) and any temporary file left by a crash.
    pub fn truncate(&self, first: u64) -> Result<(), FormatError> {
        let entries = fs::read_dir(&self.dir).map_err(|e| FormatError::io(&self.dir, e))?;
        for entry in entries {
            let entry = entry.map_err(|e| FormatError::io(&self.dir, e))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            let stale = match part_index(&name) {
                Some(k) => k >= first,
                None => crate::atomic::is_temporary(&name),
            };
            if stale {
                fs::remove_file(entry.path()).map_err(|e| FormatError::io(entry.path(), e))?;
            }
        }
        Ok(())
    }
}

/// Write `batch` as one zstd-compressed Parquet file at `dest`, atomically
/// (under a hidden temporary name, synced, then renamed), with key-value
/// `metadata`. An existing file at `dest` is replaced only once the new one
/// is complete.
pub fn write_file(
    dest: &Path,
    batch: &RecordBatch,
    metadata: &[KeyValue],
) -> Result<(), FormatError> {
    // Dictionary encoding pays only for columns that repeat (step, time,
    // box, ...); on the unique floats of positions and forces the writer
    // builds a dictionary only to abandon it. So: off, except for those.
    let mut props = WriterProperties::builder()
        .set_compression(Compression::ZSTD(
            ZstdLevel::try_new(1).expect("level 1 is valid"),
        ))
        .set_max_row_group_row_count(None)
        .set_dictionary_enabled(false)
        .set_key_value_metadata(Some(metadata.to_vec()));
    for name in REPEATING {
        props = props.set_column_dictionary_enabled(ColumnPath::from(*name), true);
    }
    let props = props.build();
    // the metadata on the Arrow schema too: pyarrow and pandas take a file's
    // metadata from its embedded Arrow schema, and so keep it when they
    // read a table and write it back
    let schema = Arc::new(
        batch.schema().as_ref().clone().with_metadata(
            metadata
                .iter()
                .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
                .collect::<std::collections::HashMap<_, _>>(),
        ),
    );
    let batch = batch
        .clone()
        .with_schema(Arc::clone(&schema))
        .expect("only the metadata differs");
    crate::atomic::write_with(dest, |file, tmp| {
        let mut writer = ArrowWriter::try_new(file, schema, Some(props))
            .map_err(|e| FormatError::parquet(tmp, e))?;
        writer
            .write(&batch)
            .map_err(|e| FormatError::parquet(tmp, e))?;
        writer
            .into_inner()
            .map_err(|e| FormatError::parquet(tmp, e))
    })
}

/// Key-value pairs as Parquet metadata.
pub fn key_values(pairs: Vec<(String, String)>) -> Vec<KeyValue> {
    pairs
        .into_iter()
        .map(|(k, v)| KeyValue::new(k, v))
        .collect()
}

/// Check that every part of a table is a whole Parquet file (the magic
/// bytes at both ends), naming the first that is not: a cheap test before
/// handing the files to another reader.
pub fn check_parts(path: &Path) -> Result<Vec<PathBuf>, FormatError> {
    use std::io::{Read, Seek, SeekFrom};
    let all = parts(path)?;
    for p in &all {
        let mut f = crate::atomic::open_input(p)?;
        let (mut head, mut tail) = ([0u8; 4], [0u8; 4]);
        let whole = f.read_exact(&mut head).is_ok()
            && f.seek(SeekFrom::End(-4)).is_ok()
            && f.read_exact(&mut tail).is_ok();
        if !(whole && &head == b"PAR1" && &tail == b"PAR1") {
            return Err(FormatError::format(
                p,
                "not a whole Parquet file: truncated, or written by another program",
            ));
        }
    }
    Ok(all)
}

/// The part files of a table, in index order. `path` may be a folder of
/// parts or a single Parquet file (a run written elsewhere).
pub fn parts(path: &Path) -> Result<Vec<PathBuf>, FormatError> {
    if path.is_file() {
        return Ok(vec![path.to_path_buf()]);
    }
    if !path.is_dir() {
        return Err(FormatError::io(
            path,
            std::io::Error::new(std::io::ErrorKind::NotFound, "no such file or folder"),
        ));
    }
    let mut found: Vec<(u64, PathBuf)> = Vec::new();
    let mut others: Vec<PathBuf> = Vec::new();
    for entry in fs::read_dir(path).map_err(|e| FormatError::io(path, e))? {
        let entry = entry.map_err(|e| FormatError::io(path, e))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if let Some(k) = part_index(&name) {
            found.push((k, entry.path()));
        } else if name.ends_with(".parquet") && !name.starts_with('.') && !name.starts_with('_') {
            others.push(entry.path());
        }
    }
    found.sort();
    others.sort();
    // the parts of a run are numbered from 0 without a gap: a missing one
    // is data lost, never something to read past
    if let Some(k) = found
        .iter()
        .enumerate()
        .position(|(k, (i, _))| *i != k as u64)
    {
        return Err(FormatError::format(
            path.join(part_name(k as u64)),
            format!(
                "is missing: the table holds parts up to {} but not this one (deleted or lost); the data \
                 of that snapshot interval are gone, so the run must be resumed from an earlier checkpoint or run again",
                part_name(found[found.len() - 1].0)
            ),
        ));
    }
    let mut all: Vec<PathBuf> = found.into_iter().map(|(_, p)| p).collect();
    all.extend(others);
    if all.is_empty() {
        return Err(FormatError::format(path, "folder holds no Parquet parts"));
    }
    Ok(all)
}

/// One unit of output work, run on the writer thread.
pub type Task = Box<dyn FnOnce() -> Result<(), FormatError> + Send>;

/// A thread that writes while the simulation steps on: batches of tasks run
/// in submission order (parts before the checkpoint that names them), at
/// most one batch waiting, so a slow disk slows the run instead of piling up
/// memory. The first error stops the thread and is returned by the next
/// [`Self::submit`] or by [`Self::finish`].
#[derive(Debug)]
pub struct BackgroundWriter {
    tx: Option<std::sync::mpsc::SyncSender<Vec<Task>>>,
    handle: Option<std::thread::JoinHandle<Result<(), FormatError>>>,
}

impl BackgroundWriter {
    /// Start the writer thread.
    pub fn spawn() -> Self {
        let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<Task>>(1);
        let handle = std::thread::Builder::new()
            .name("cg-writer".into())
            .spawn(move || {
                for batch in rx {
                    for task in batch {
                        task()?;
                    }
                }
                Ok(())
            })
            .expect("the writer thread starts");
        Self {
            tx: Some(tx),
            handle: Some(handle),
        }
    }

    /// Queue a batch of tasks.
    pub fn submit(&mut self, batch: Vec<Task>) -> Result<(), FormatError> {
        let sent = self.tx.as_ref().is_some_and(|tx| tx.send(batch).is_ok());
        if sent { Ok(()) } else { self.finish() }
    }

    /// Wait for everything queued to be written.
    pub fn finish(&mut self) -> Result<(), FormatError> {
        self.tx = None;
        match self.handle.take() {
            Some(h) => h.join().unwrap_or_else(|_| {
                Err(FormatError::Output {
                    path: ".".into(),
                    message: "the writer thread panicked".into(),
                })
            }),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arrow_array::{ArrayRef, Float64Array, LargeStringArray, StringArray, StringViewArray};

    /// The values' checksum sees values, not layout: columns in another
    /// order or text in another of Arrow's layouts give the same checksum;
    /// one changed value (-0.0 to 0.0) another.
    #[test]
    fn values_digest_sees_values_not_layout() {
        let x: ArrayRef = Arc::new(Float64Array::from(vec![1.0, -0.0, f64::NAN]));
        let words = vec!["a", "", "bc"];
        let batch = |text: ArrayRef, x: ArrayRef, reversed: bool| {
            let mut cols = vec![("x", x), ("t", text)];
            if reversed {
                cols.reverse();
            }
            RecordBatch::try_from_iter(cols).unwrap()
        };
        let plain = values_digest(&[batch(
            Arc::new(StringArray::from(words.clone())),
            x.clone(),
            false,
        )]);
        assert!(plain.is_some());
        for (text, reversed) in [
            (
                Arc::new(LargeStringArray::from(words.clone())) as ArrayRef,
                false,
            ),
            (
                Arc::new(StringViewArray::from(words.clone())) as ArrayRef,
                true,
            ),
        ] {
            assert_eq!(values_digest(&[batch(text, x.clone(), reversed)]), plain);
        }
        let changed: ArrayRef = Arc::new(Float64Array::from(vec![1.0, 0.0, f64::NAN]));
        let other = values_digest(&[batch(Arc::new(StringArray::from(words)), changed, false)]);
        assert_ne!(other, plain);
    }
}
