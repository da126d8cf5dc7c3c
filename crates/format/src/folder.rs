//! The run folder as a whole: what each of its files is called, and the
//! check that says what state every one of them is in. `cg check` prints
//! the check; the readers run its quick form before they trust a run's
//! tables, so a lost, truncated or foreign part is an error that names the
//! file, never a result quietly computed on less data.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};

use arrow_array::{Array, Int64Array};
use arrow_schema::DataType;
use parquet::arrow::ProjectionMask;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use serde::Serialize;

use crate::checkpoint::{self, Header};
use crate::error::FormatError;
use crate::files::{self, holds_a_run};
use crate::lock::RunLock;
use crate::output::{PartDigest, part_index, part_name};
use crate::schema;
use crate::status::Status;
use cg_model::cadence::Cadence;
use cg_model::params::Params;

/// How much of every part [`check`] reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Depth {
    /// Footers, schemas, the `step` column, and each part's bytes against
    /// the checksum the checkpoint recorded: finds a lost, truncated,
    /// foreign, misplaced or altered part without decoding the data.
    Quick,
    /// Also decode every column of every part, as an analysis would: finds
    /// damage inside a part's data as well.
    Full,
}

/// What state a file is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Health {
    /// As it should be.
    Ok,
    /// Worth knowing, and harmless: a part written after the checkpoint
    /// (a resume rewrites it), a temporary left by a kill, a lock held by
    /// the process writing the run now.
    Note,
    /// Damaged or lost: what is read from the run would be wrong or
    /// incomplete.
    Damaged,
}

/// One file (or one that should be there) and its state.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FileState {
    /// The file.
    pub path: PathBuf,
    /// Its state.
    pub health: Health,
    /// What was found, in a few words, with what to do when it is damaged.
    pub what: String,
}

/// The state of every file of a run folder.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FolderCheck {
    /// The run folder.
    pub dir: PathBuf,
    /// Every file looked at, in folder order (checkpoint, copies, tables).
    pub files: Vec<FileState>,
    /// Whether the checkpoint could be read (it may still be another
    /// run's, which [`Self::files`] says).
    pub checkpoint_read: bool,
}

impl FolderCheck {
    /// The damaged files.
    pub fn damaged(&self) -> impl Iterator<Item = &FileState> {
        self.files.iter().filter(|f| f.health == Health::Damaged)
    }

    /// The first damage that matters to a reader, as the error it
    /// returns, naming the file: all but a damaged status.json, which says
    /// only where the run stands, and an unreadable checkpoint, which only a
    /// resume needs (the readers take the parameters from the tables then,
    /// [`crate::read::run_params`]). A readable checkpoint of another run
    /// is refused: its parameters would be read as this run's.
    pub fn first_damage(&self) -> Result<(), FormatError> {
        let status = self.dir.join(files::STATUS);
        let ckpt = self.dir.join(files::CHECKPOINT);
        let harmless = |p: &Path| *p == status || (*p == ckpt && !self.checkpoint_read);
        match self.damaged().find(|f| !harmless(&f.path)) {
            None => Ok(()),
            Some(f) => Err(FormatError::format(
                &f.path,
                format!(
                    "{} (`cg check {}` lists the state of every file)",
                    f.what,
                    self.dir.display()
                ),
            )),
        }
    }
}

/// Refuse `path` as an output of another command where it is one of a
/// run's own files (its checkpoint, a table, a part) or a sweep's (its
/// manifest, summary, Slurm scripts): writing there would destroy them.
/// The folder it goes into is judged as it really is (links and `.`
/// resolved), so a link to a table folder, or a working folder inside one,
/// is no way around it.
pub fn refuse_run_file(path: &Path) -> Result<(), FormatError> {
    let parent = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    refuse_in(path, parent)?;
    match std::fs::canonicalize(parent) {
        Ok(real) => refuse_in(path, &real),
        Err(_) => Ok(()),
    }
}

/// [`refuse_run_file`] for `path` written into the folder `parent`.
fn refuse_in(path: &Path, parent: &Path) -> Result<(), FormatError> {
    let name = |p: &Path| p.file_name().map(|n| n.to_string_lossy().into_owned());
    let own = files::OWN;
    let in_run = name(path)
        .is_some_and(|n| own.contains(&n.as_str()) || files::TABLES.contains(&n.as_str()))
        && holds_a_run(parent);
    let in_table = name(parent).is_some_and(|n| files::TABLES.contains(&n.as_str()))
        && parent.parent().is_some_and(holds_a_run);
    if in_run || in_table {
        return Err(FormatError::Output {
            path: path.to_path_buf(),
            message: "is one of the files of a run, which writing there would destroy: choose an output outside \
                      the run's own files (beside them is fine)"
                .into(),
        });
    }
    let is_sweep = |dir: &Path| dir.join(crate::files::sweep::MANIFEST).is_file();
    let in_sweep = name(path)
        .is_some_and(|n| n == crate::files::sweep::MANIFEST || n == crate::files::sweep::SUMMARY)
        && is_sweep(parent);
    let in_scripts = name(parent).is_some_and(|n| n == crate::files::sweep::SCRIPTS)
        && parent.parent().is_some_and(is_sweep);
    if in_sweep || in_scripts {
        return Err(FormatError::Output {
            path: path.to_path_buf(),
            message: "is one of the files of a sweep (its manifest, summary or Slurm scripts), which writing there \
                      would destroy: choose another output"
                .into(),
        });
    }
    Ok(())
}

/// The message of `e` without the path it starts with, when that path is
/// `path` (the check lists the path beside it).
fn reason(e: &FormatError, path: &Path) -> String {
    let s = e.to_string();
    let prefix = format!("{}: ", path.display());
    s.strip_prefix(&prefix).map_or(s.clone(), str::to_string)
}

struct Report {
    files: Vec<FileState>,
}

impl Report {
    fn add(&mut self, path: PathBuf, health: Health, what: impl Into<String>) {
        self.files.push(FileState {
            path,
            health,
            what: what.into(),
        });
    }

    /// Call the file added last damaged, for `what`.
    fn damage_last(&mut self, what: String) {
        let state = self.files.last_mut().expect("a file was added");
        state.health = Health::Damaged;
        state.what = what;
    }
}

/// Check every file of the run in `dir`. Fails only when `dir` is not a
/// folder holding a run; everything found inside is reported, not raised.
pub fn check(dir: &Path, depth: Depth) -> Result<FolderCheck, FormatError> {
    files::expect(dir, files::Kind::Other)?;
    if !holds_a_run(dir) {
        return Err(FormatError::Output {
            path: dir.to_path_buf(),
            message: files::Kind::Other.refusal(files::Kind::Other),
        });
    }
    let mut r = Report { files: Vec::new() };
    check_links(dir, &mut r);
    let header = check_checkpoint(dir, &mut r);
    let params = match &header {
        Some(h) => Some(h.params.clone()),
        None => files::TABLES
            .iter()
            .map(|t| dir.join(t))
            .filter(|t| t.exists())
            .find_map(|t| crate::read::embedded_params(&t).ok().flatten()),
    };
    check_copy(dir, params.as_ref(), header.is_some(), &mut r);
    check_status(dir, header.as_ref(), &mut r);
    let lock = dir.join(files::LOCK);
    if let Some(holder) = RunLock::holder(dir) {
        r.add(
            lock,
            Health::Note,
            format!("held by {holder}: a process is writing this run now"),
        );
    } else if lock.exists() {
        r.add(lock, Health::Ok, "free");
    }
    let mut steps: BTreeMap<&str, Vec<Option<(i64, i64)>>> = BTreeMap::new();
    for table in files::TABLES {
        let wanted = table != files::CONTACTS || params.as_ref().is_none_or(|p| p.output.contacts);
        if wanted {
            let s = check_table(dir, table, header.as_ref(), depth, &mut r);
            steps.insert(table, s);
        }
    }
    // the last part the checkpoint counts was written with it, from the
    // same parameters: a checkpoint of another run shows here, and is the
    // cause of whatever else disagrees with it
    if let Some(h) = header.as_ref().filter(|h| h.next_part > 0) {
        let theirs = steps.keys().find_map(|table| {
            let last = dir.join(table).join(part_name(h.next_part - 1));
            if let Some(p) = crate::read::part_params(&last).ok().flatten() {
                let diff = crate::read::differences(&h.params, &p);
                return (!diff.is_empty()).then_some((last, diff));
            }
            // that part lost (or another run's checkpoint counts more): the
            // first was written with the same parameters but the strain,
            // which an extension raises
            let first = dir.join(table).join(part_name(0));
            let p = crate::read::part_params(&first).ok().flatten()?;
            let diff: Vec<_> = crate::read::differences(&h.params, &p)
                .into_iter()
                .filter(|(key, _, _)| key != "shear.strain")
                .collect();
            (!diff.is_empty()).then_some((first, diff))
        });
        if theirs.is_none() {
            check_embedded(dir, &h.params, &mut r);
        }
        if let Some((last, diff)) = theirs {
            let ckpt = dir.join(files::CHECKPOINT);
            let state = r
                .files
                .iter_mut()
                .find(|f| f.path == ckpt)
                .expect("checked first");
            state.health = Health::Damaged;
            state.what = format!(
                "belongs to another run: {} ({} says so); restore the run's own checkpoint, or \
                 delete it to read the tables (the run then cannot be resumed)",
                crate::read::listed(&diff, "the tables"),
                last.strip_prefix(dir).unwrap_or(&last).display()
            );
        }
    }
    if let (None, Some(p)) = (&header, &params) {
        check_embedded(dir, p, &mut r);
    }
    // every snapshot step writes a series row: without the checkpoint's
    // count of parts, a series ending before the last snapshot shows that
    // its last parts are lost
    let last_step = |t: &str| {
        steps
            .get(t)
            .and_then(|s| s.iter().rev().find_map(|x| *x))
            .map(|(_, last)| last)
    };
    if let (None, Some(series), Some(snapshot)) = (
        &header,
        last_step(files::SERIES),
        last_step(files::PARTICLES),
    ) && series < snapshot
    {
        r.add(
            dir.join(files::SERIES),
            Health::Damaged,
            format!(
                "ends at step {series}, before the last snapshot (step {snapshot}): every snapshot \
                 step writes a series row, so its last parts are lost; restore them from a copy, or \
                 run the run again"
            ),
        );
    }
    // a snapshot's particle and contact parts are taken at the same step
    // (a run's parts, that is: another tool splits each table where it likes)
    if let (Some(a), Some(b), Some(_)) = (
        steps.get(files::PARTICLES),
        steps.get(files::CONTACTS),
        &header,
    ) {
        for (k, (x, y)) in a.iter().zip(b).enumerate() {
            if let (Some(x), Some(y)) = (x, y)
                && x.0 != y.0
            {
                r.add(
                    dir.join(files::CONTACTS).join(part_name(k as u64)),
                    Health::Damaged,
                    format!(
                        "is at step {} where {} is at step {}: the two tables come from different runs",
                        y.0,
                        Path::new(files::PARTICLES).join(part_name(k as u64)).display(),
                        x.0
                    ),
                );
            }
        }
    }
    Ok(FolderCheck {
        dir: dir.to_path_buf(),
        files: r.files,
        checkpoint_read: header.is_some(),
    })
}

/// Every part whose embedded configuration (`cg.config`) is not the run's
/// `params`, strain aside (an extended run's earlier parts were written
/// for a smaller one): a part of another run, which a reader would mix
/// into this one's data. Parts without a configuration (another tool's)
/// and unreadable ones (reported by the part check) are left to the rest
/// of the check.
fn check_embedded(dir: &Path, params: &Params, r: &mut Report) {
    for table in files::TABLES {
        let path = dir.join(table);
        let parts: Vec<PathBuf> = if path.is_file() {
            vec![path]
        } else {
            std::fs::read_dir(&path)
                .into_iter()
                .flatten()
                .flatten()
                .filter(|e| part_index(&e.file_name().to_string_lossy()).is_some())
                .map(|e| e.path())
                .collect()
        };
        for part in parts {
            let Ok(Some(mut theirs)) = crate::read::part_params(&part) else {
                continue;
            };
            theirs.shear.strain = params.shear.strain;
            if theirs != *params {
                let diff = crate::read::differences(params, &theirs);
                r.add(
                    part,
                    Health::Damaged,
                    format!(
                        "was written by another run: {}; move it out of this run's table",
                        crate::read::listed(&diff, "the part")
                    ),
                );
            }
        }
    }
}

/// Every file a run writes, and every part of its tables, that is a
/// symbolic link: a write through it would land in another file, and a
/// read would take another run's data for this one's.
fn check_links(dir: &Path, r: &mut Report) {
    let own = files::OWN;
    let mut paths: Vec<PathBuf> = own
        .iter()
        .chain(files::TABLES.iter())
        .map(|f| dir.join(f))
        .collect();
    for table in files::TABLES {
        if let Ok(entries) = std::fs::read_dir(dir.join(table)) {
            paths.extend(entries.flatten().map(|e| e.path()));
        }
    }
    for path in paths {
        if let Ok(target) = std::fs::read_link(&path) {
            r.add(
                path,
                Health::Damaged,
                format!(
                    "is a symbolic link (to {}): a run's files are its own, and a write would follow it; \
                     replace the link with a copy of the file, or remove it",
                    target.display()
                ),
            );
        }
    }
}

/// How many particle parts (snapshots) the run in `dir` wrote: more than
/// one means it had a checkpoint, which a run stopped in its preparation
/// has not.
pub fn snapshots_written(dir: &Path) -> usize {
    std::fs::read_dir(dir.join(files::PARTICLES))
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| part_index(&e.file_name().to_string_lossy()).is_some())
        .count()
}

fn check_checkpoint(dir: &Path, r: &mut Report) -> Option<Header> {
    let path = dir.join(files::CHECKPOINT);
    if !path.exists() {
        let snapshots = snapshots_written(dir);
        r.add(
            path,
            Health::Note,
            if snapshots > 1 {
                format!(
                    "none, though the tables hold {snapshots} snapshots: the run can be read but not resumed \
                     or extended"
                )
            } else {
                "none: the run was stopped before its first checkpoint (`cg run --resume` starts it again)"
                    .to_string()
            },
        );
        return None;
    }
    match checkpoint::read(&path) {
        Ok((h, state)) => {
            let total = match h.params.validate() {
                Ok(v) => Cadence::of(&v).total,
                Err(e) => {
                    r.add(
                        path,
                        Health::Note,
                        format!(
                            "step {}, {} parts per table; its parameters are refused now ({e}), so it cannot \
                             be resumed as it is",
                            h.step, h.next_part
                        ),
                    );
                    return Some(h);
                }
            };
            r.add(
                path,
                Health::Ok,
                format!(
                    "step {} of {total} (strain {:.4} of {}), {} parts per table",
                    h.step,
                    state.strain(),
                    h.params.shear.strain,
                    h.next_part
                ),
            );
            Some(h)
        }
        Err(e) => {
            r.add(
                path.clone(),
                Health::Damaged,
                format!(
                    "{}: the run cannot be resumed; its tables up to the damage stay readable",
                    reason(&e, &path)
                ),
            );
            None
        }
    }
}

fn check_copy(dir: &Path, params: Option<&Params>, from_checkpoint: bool, r: &mut Report) {
    let path = dir.join(files::CONFIG);
    if !path.exists() {
        r.add(
            path,
            Health::Note,
            "none (only a copy for people: the run's files hold its parameters)",
        );
        return;
    }
    let written = crate::atomic::text_of(&path)
        .map_err(|e| reason(&e, &path))
        .and_then(|t| Params::from_toml(&t).map_err(|e| e.to_string()));
    let source = if from_checkpoint {
        files::CHECKPOINT
    } else {
        "the tables' cg.config"
    };
    match (written, params) {
        (Err(e), _) => r.add(
            path,
            Health::Damaged,
            format!("does not parse ({e}): restore it, or delete it (the run's files keep the parameters)"),
        ),
        (Ok(w), Some(p)) => {
            let diff = crate::read::differences(&w, p);
            if let Some(s) = crate::read::pending_extension(dir, p) {
                r.add(
                    path,
                    Health::Note,
                    format!(
                        "asks for strain {s}, the checkpoint for {}: an extension stopped before its first \
                         checkpoint, which `cg run --resume` completes",
                        p.shear.strain
                    ),
                );
            } else if diff.is_empty() {
                r.add(path, Health::Ok, format!("agrees with {source}"));
            } else {
                r.add(
                    path,
                    Health::Damaged,
                    format!(
                        "disagrees with the run's own record: {}; restore it, or delete it",
                        crate::read::listed(&diff, source)
                    ),
                );
            }
        }
        // nothing to compare with: a run stopped during its preparation,
        // which a resume starts again from this very file
        (Ok(_), None) => r.add(
            path,
            Health::Ok,
            "parses; the run has no other record yet, so a resume starts from it",
        ),
    }
}

fn check_status(dir: &Path, header: Option<&Header>, r: &mut Report) {
    let path = dir.join(files::STATUS);
    if !path.exists() {
        r.add(path, Health::Note, "none");
        return;
    }
    match Status::read(dir) {
        Ok(s) => {
            let phase = format!("{:?}", s.phase).to_lowercase();
            let mut what = format!(
                "{phase} at step {} of {} (strain {:.4})",
                s.step, s.total_steps, s.strain
            );
            if let Some(m) = &s.message {
                what.push_str(&format!(": {m}"));
            }
            let health = match (s.phase, header) {
                (crate::status::Phase::Failed, _) => Health::Note,
                // the status is written after the checkpoint it reports
                (_, Some(h)) if s.step > h.step => {
                    what.push_str(&format!(
                        "; but the checkpoint is at step {}: not what the run wrote; `cg run --resume` rewrites it",
                        h.step
                    ));
                    Health::Damaged
                }
                (crate::status::Phase::Finished, Some(h)) if h.step < s.total_steps => {
                    what.push_str(&format!(
                        "; but the checkpoint is at step {}: `cg run --resume` completes it",
                        h.step
                    ));
                    Health::Damaged
                }
                _ => Health::Ok,
            };
            r.add(path, health, what);
        }
        Err(e) => r.add(
            path.clone(),
            Health::Damaged,
            format!(
                "does not parse ({}): the run's state cannot be told; `cg run --resume` rewrites it",
                reason(&e, &path)
            ),
        ),
    }
}

/// The columns a reader needs in each table, with their types (later
/// additions such as `shear_rate` or the energy account are optional, so
/// files written before them still pass).
fn required(table: &str) -> Vec<(String, DataType)> {
    let own = |c: &[(&str, DataType)], skip: &[&str]| -> Vec<(String, DataType)> {
        c.iter()
            .filter(|(n, _)| !skip.contains(n))
            .map(|(n, t)| (n.to_string(), t.clone()))
            .collect()
    };
    match table {
        files::PARTICLES => own(schema::PARTICLE_COLUMNS, &["shear_rate"]),
        files::CONTACTS => own(schema::CONTACT_COLUMNS, &[]),
        _ => schema::series_columns()
            .into_iter()
            .take_while(|n| n != "kinetic_energy")
            .map(|n| {
                let t = if n == "step" {
                    DataType::Int64
                } else {
                    DataType::Float64
                };
                (n, t)
            })
            .collect(),
    }
}

/// Check one table; returns each part's first and last step (None where
/// the part is missing or unreadable).
fn check_table(
    dir: &Path,
    table: &str,
    header: Option<&Header>,
    depth: Depth,
    r: &mut Report,
) -> Vec<Option<(i64, i64)>> {
    let path = dir.join(table);
    let expected = header.map(|h| h.next_part);
    if !path.exists() {
        let (health, what) = match expected {
            Some(n) if n > 0 => (
                Health::Damaged,
                format!(
                    "is missing, where the checkpoint counts {n} parts: the run's data are lost; run it again"
                ),
            ),
            _ => (Health::Note, "none yet".to_string()),
        };
        r.add(path, health, what);
        return Vec::new();
    }
    let need = required(table);
    if path.is_file() {
        let s = check_part(&path, &need, depth, false, r);
        return vec![s];
    }
    let Some((parts, extra)) = list_parts(&path, r) else {
        return Vec::new();
    };
    let count = parts.keys().next_back().map_or(0, |k| k + 1);
    let mut steps = Vec::new();
    let mut last: Option<i64> = None;
    for k in 0..count {
        let Some(p) = parts.get(&k) else {
            r.add(
                path.join(part_name(k)),
                Health::Damaged,
                format!(
                    "is missing: the table holds parts up to {} but not this one; the data of its snapshot \
                     interval are lost, so run it again (or restore the part from a copy)",
                    part_name(count - 1)
                ),
            );
            steps.push(None);
            continue;
        };
        let s = check_counted_part(table, k, p, &need, header, depth, last, r);
        if let Some((_, end)) = s {
            last = Some(end);
        }
        steps.push(s);
    }
    if let Some(n) = expected
        && count < n
    {
        let and_after = if count + 1 < n {
            format!(", and so are the parts after it up to {}", part_name(n - 1))
        } else {
            String::new()
        };
        r.add(
            path.join(part_name(count)),
            Health::Damaged,
            format!(
                "is missing{and_after}: the checkpoint counts {n} parts, so the end of the run's data is lost; \
                 run it again"
            ),
        );
    }
    let no_extra = extra.is_empty();
    for p in extra {
        let (health, what) = if header.is_some() {
            (
                Health::Damaged,
                "is not a part of this run, yet readers would read it with the run's parts: move it out",
            )
        } else {
            (
                Health::Note,
                "a Parquet file outside the part numbering: readers read it after the parts",
            )
        };
        r.add(p, health, what);
    }
    if count == 0 && no_extra && expected.is_none_or(|n| n == 0) {
        r.add(path, Health::Note, "holds no parts yet");
    }
    steps
}

/// The parts of the table folder `path` by number, and the other Parquet
/// files in it; leftover temporaries are noted in `r`. `None` (noted as
/// damage) when the folder cannot be listed.
fn list_parts(path: &Path, r: &mut Report) -> Option<(BTreeMap<u64, PathBuf>, Vec<PathBuf>)> {
    let entries = match std::fs::read_dir(path) {
        Ok(e) => e,
        Err(e) => {
            r.add(
                path.to_path_buf(),
                Health::Damaged,
                format!("cannot be listed: {e}"),
            );
            return None;
        }
    };
    let mut parts = BTreeMap::new();
    let mut extra = Vec::new();
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if let Some(k) = part_index(&name) {
            parts.insert(k, entry.path());
        } else if crate::atomic::is_temporary(&name) {
            r.add(
                entry.path(),
                Health::Note,
                "a temporary left by a process stopped while writing it; the next resume removes it",
            );
        } else if name.ends_with(".parquet") && !name.starts_with(['.', '_']) {
            extra.push(entry.path());
        }
    }
    Some((parts, extra))
}

fn plural(n: i64) -> &'static str {
    if n == 1 { "" } else { "s" }
}

/// Read one part as the readers do, with their checks of the values
/// (finite numbers, positions inside the box).
fn values_of(table: &str, part: &Path, need: &[(String, DataType)]) -> Result<(), FormatError> {
    match table {
        files::PARTICLES => crate::read::read_snapshots(part).map(drop),
        files::CONTACTS => crate::read::read_contacts(part).map(drop),
        _ => {
            let t = crate::read::read_table(part)?;
            need.iter()
                .filter(|(_, k)| *k == DataType::Float64)
                .try_for_each(|(n, _)| t.f64s(n).map(drop))
        }
    }
}

/// Whether the Parquet file at `path` says this build's Parquet writer
/// wrote it (its `created_by`), or `None` where it cannot be read.
fn written_here(path: &Path) -> Option<bool> {
    let file = crate::atomic::open_input(path).ok()?;
    let b = ParquetRecordBatchReaderBuilder::try_new(file).ok()?;
    Some(
        b.metadata().file_metadata().created_by()
            == Some(parquet::file::properties::DEFAULT_CREATED_BY),
    )
}

/// Check part `k` of `table` at `p`, and what only the run can say of it:
/// its checksum as recorded, its steps after `before` (where the part
/// before ends), whether it lies past the checkpoint.
#[allow(clippy::too_many_arguments)]
fn check_counted_part(
    table: &str,
    k: u64,
    p: &Path,
    need: &[(String, DataType)],
    header: Option<&Header>,
    depth: Depth,
    before: Option<i64>,
    r: &mut Report,
) -> Option<(i64, i64)> {
    // without a checkpoint the parts may be another tool's, which splits a
    // table where it likes and need not keep the steps in order (the
    // readers sort them); a run's parts follow one another
    let s = check_part(p, need, depth, header.is_some(), r);
    if depth == Depth::Full
        && r.files.last().is_some_and(|f| f.health == Health::Ok)
        && let Err(e) = values_of(table, p, need)
    {
        r.damage_last(format!(
            "{}: restore it from a copy, or run the run again",
            reason(&e, p)
        ));
    }
    // a part changed since it was written says so, whatever else is wrong
    // with it: that is the cause
    let recorded = header.and_then(|h| h.digests.get(table)?.get(k as usize));
    if let Some(want) = recorded
        && let Ok(found) = PartDigest::of_file(p)
        && !want.same_bytes(&found)
    {
        // a part another program wrote again (its codec, its layout) may
        // hold the same values and metadata in other bytes, and then only
        // those decide (metadata it dropped is no change of the run's); in a
        // part this writer wrote, any other byte is damage
        let values = want.values.and_then(|w| {
            if written_here(p)? {
                return None;
            }
            let now = crate::read::read_table(p).ok()?;
            let meta = crate::output::metadata_digest(
                now.metadata.iter().map(|(k, v)| (k.as_str(), v.as_str())),
            );
            Some(
                crate::output::values_digest(&now.batches) == Some(w)
                    && (meta.is_none() || meta == want.metadata),
            )
        });
        if values == Some(true) {
            let state = r.files.last_mut().expect("check_part added it");
            if state.health == Health::Ok {
                state.health = Health::Note;
            }
            state
                .what
                .push_str(" (written again since, by another program or codec: its values are those the run wrote)");
        } else if values == Some(false) {
            r.damage_last(
                "its values or metadata differ from the checksum the checkpoint recorded of those written (an edit, a \
                 flipped bit, another run's part): restore it from a copy, or run the run again"
                    .into(),
            );
        } else {
            // a checkpoint from before the values' checksum cannot tell
            // another program's rewrite from a change
            let older = if want.values.is_none() {
                " (this checkpoint predates the values' checksum, so a rewrite by another program with the same \
                 values cannot be told from a change)"
            } else {
                ""
            };
            r.damage_last(if found.bytes != want.bytes {
                format!(
                    "is {} bytes, where the checkpoint recorded {} as written: changed since{older}; restore it \
                     from a copy, or run the run again",
                    found.bytes, want.bytes
                )
            } else {
                format!(
                    "its bytes differ from the checksum the checkpoint recorded as written (a flipped bit, an \
                     edit){older}: restore it from a copy, or run the run again"
                )
            });
        }
    }
    if let (Some((first, _)), Some(before), Some(_)) = (s, before, header)
        && first <= before
    {
        r.damage_last(format!(
            "starts at step {first}, not after step {before} where the part before it ends: a part of another \
             run, or a copy; restore the original"
        ));
    }
    if header.is_some_and(|h| k >= h.next_part) {
        let state = r.files.last_mut().expect("check_part added it");
        if state.health == Health::Ok {
            state.health = Health::Note;
            state.what.push_str(
                ": written after the checkpoint (the run was stopped between the two); a resume rewrites it",
            );
        } else {
            state
                .what
                .push_str(" (it lies past the checkpoint: a resume deletes and rewrites it)");
        }
    }
    s
}

/// Check one Parquet file of a table: readable, with the columns `need`
/// of the types a run writes, and (at `Depth::Full`) its data decoding.
/// A part a run wrote must hold its steps in order (`in_order`); a table
/// written elsewhere may not, and its readers sort it. Returns the span of
/// steps it holds.
fn check_part(
    path: &Path,
    need: &[(String, DataType)],
    depth: Depth,
    in_order: bool,
    r: &mut Report,
) -> Option<(i64, i64)> {
    let mut damaged = |what: String| {
        r.files.push(FileState {
            path: path.to_path_buf(),
            health: Health::Damaged,
            what,
        });
        None
    };
    let open = || -> Result<ParquetRecordBatchReaderBuilder<File>, String> {
        let file = crate::atomic::open_input(path).map_err(|e| reason(&e, path))?;
        ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| {
            format!("not a readable Parquet file ({e}): truncated, or written by another program")
        })
    };
    let builder = match open() {
        Ok(b) => b,
        Err(e) => return damaged(e),
    };
    let schema = builder.schema().clone();
    for (name, kind) in need {
        match schema.field_with_name(name) {
            Ok(f) if f.data_type() == kind => {}
            Ok(f) => {
                return damaged(format!(
                    "column '{name}' has type {}, where a cg run writes {kind}: written by another program",
                    f.data_type()
                ));
            }
            Err(_) => {
                return damaged(format!(
                    "lacks column '{name}': not a part of this table (written by another program, or another table's part)"
                ));
            }
        }
    }
    let rows = builder.metadata().file_metadata().num_rows();
    let step_at = schema.index_of("step").expect("required above");
    let mask = ProjectionMask::roots(builder.parquet_schema(), [step_at]);
    let reader = if depth == Depth::Full {
        builder.build()
    } else {
        builder.with_projection(mask).build()
    };
    let mut steps: Vec<i64> = Vec::new();
    match reader {
        Ok(reader) => {
            for batch in reader {
                match batch {
                    Ok(b) => {
                        let c = b
                            .column_by_name("step")
                            .and_then(|c| c.as_any().downcast_ref::<Int64Array>());
                        if let Some(c) = c {
                            steps.extend(c.iter().flatten());
                        }
                    }
                    Err(e) => return damaged(format!("its data are damaged: {e}")),
                }
            }
        }
        Err(e) => return damaged(format!("its data cannot be read: {e}")),
    }
    let sorted = steps.is_sorted();
    if in_order && !sorted {
        return damaged("its steps go backwards: not written by a cg run".into());
    }
    let span = steps
        .iter()
        .min()
        .zip(steps.iter().max())
        .map(|(a, b)| (*a, *b));
    let order = if sorted {
        ""
    } else {
        " (rows not in step order: the readers sort them)"
    };
    r.files.push(FileState {
        path: path.to_path_buf(),
        health: Health::Ok,
        what: match span {
            Some((a, b)) if a == b => format!("{rows} row{} at step {a}{order}", plural(rows)),
            Some((a, b)) => format!("{rows} row{}, steps {a} to {b}{order}", plural(rows)),
            None => "no rows".into(),
        },
    });
    span
}
