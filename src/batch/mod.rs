//! Batch bakes: which files a command line names, where each one's outputs go,
//! which shard of a batch this machine bakes, and running the bakes on a pool
//! of jobs where one failing file never stops the others.
//!
//! Why here and not in the binary: build engineers drive bakes from their own
//! tools too, and the rules (output layout, shard membership, the up-to-date
//! check) must be the same however the library is called. No wgpu types here;
//! the one shared [`Evaluator`] is passed in.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

pub mod project;
pub mod stamp;

use crate::config::BakeConfig;
use crate::error::BakeError;
use crate::pipeline::{bake_with, BakeReport};
use crate::progress::Progress;
use crate::stages::evaluate::Evaluator;
use project::ProjectError;
use stamp::StampError;

/// One input file of a batch and where its outputs go.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BatchItem {
    /// The glTF/GLB file.
    pub input: PathBuf,
    /// Its name within the batch: the path relative to the directory argument
    /// it was found in, or the file name of a file argument ('/'-separated).
    pub name: String,
    /// Folder that receives its maps, baked glTF and stamp.
    pub output_dir: PathBuf,
    /// The folder its `aobake.toml` lookup stops at (the directory argument, or the file's own folder).
    pub root: PathBuf,
}

/// Why the inputs of a batch could not be listed.
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    /// A directory could not be read.
    #[error("cannot list a directory ({reason}): {path}")]
    List {
        /// What went wrong.
        reason: String,
        /// The directory.
        path: PathBuf,
    },
    /// Two inputs would write the same output folder.
    #[error("two inputs would write the same output folder {output}: {a} and {b}")]
    Collision {
        /// The shared output folder.
        output: PathBuf,
        /// First input.
        a: PathBuf,
        /// Second input.
        b: PathBuf,
    },
    /// A directory argument holds no glTF/GLB file.
    #[error("no .gltf or .glb file found: {0}")]
    Empty(PathBuf),
}

/// True for the files a batch bakes: `.gltf`/`.glb`, not the baker's own outputs.
pub fn is_bake_input(path: &Path) -> bool {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    let lower = name.to_ascii_lowercase();
    (lower.ends_with(".gltf") || lower.ends_with(".glb"))
        && !lower.ends_with(".baked.glb")
        && !lower.ends_with(".baked.gltf")
        && !name.starts_with('.')
}

/// Lists the files `inputs` name. A single file argument keeps the plain
/// layout (its outputs go straight into `output`); otherwise each file gets
/// `output/<relative folder>/<stem>/`. Directories are searched recursively
/// (symlinks followed), skipping `output` itself and hidden entries. Missing
/// paths are kept as items, so that they fail with a load error naming them.
/// The list is sorted by name and duplicates (the same file twice) dropped.
pub fn discover(inputs: &[PathBuf], output: &Path) -> Result<Vec<BatchItem>, BatchError> {
    if let [one] = inputs {
        if !one.is_dir() {
            return Ok(vec![BatchItem {
                input: one.clone(),
                name: file_name(one),
                output_dir: output.to_path_buf(),
                root: parent(one),
            }]);
        }
    }
    let out_canon = output.canonicalize().ok();
    let mut items = Vec::new();
    for arg in inputs {
        if !arg.is_dir() {
            items.push(item(arg.clone(), file_name(arg), output, parent(arg)));
            continue;
        }
        let before = items.len();
        let walk = walkdir::WalkDir::new(arg)
            .follow_links(true)
            .sort_by_file_name();
        let mut it = walk.into_iter();
        while let Some(entry) = it.next() {
            let entry = entry.map_err(|e| BatchError::List {
                reason: e.to_string(),
                path: e.path().unwrap_or(arg).to_path_buf(),
            })?;
            let hidden = entry.depth() > 0 && entry.file_name().to_string_lossy().starts_with('.');
            if entry.file_type().is_dir() {
                let is_out = out_canon.is_some() && entry.path().canonicalize().ok() == out_canon;
                if hidden || is_out {
                    it.skip_current_dir();
                }
                continue;
            }
            if hidden || !is_bake_input(entry.path()) {
                continue;
            }
            let rel = entry.path().strip_prefix(arg).unwrap_or(entry.path());
            let name = rel
                .components()
                .map(|c| c.as_os_str().to_string_lossy())
                .collect::<Vec<_>>()
                .join("/");
            items.push(item(entry.path().to_path_buf(), name, output, arg.clone()));
        }
        if items.len() == before {
            return Err(BatchError::Empty(arg.clone()));
        }
    }
    items.sort_by(|a, b| a.name.cmp(&b.name).then(a.input.cmp(&b.input)));
    // The same file named twice (a file argument inside a directory argument).
    let mut seen = BTreeMap::new();
    items.retain(|i| {
        let key = i.input.canonicalize().unwrap_or_else(|_| i.input.clone());
        seen.insert(key, ()).is_none()
    });
    let mut outputs: BTreeMap<&Path, &Path> = BTreeMap::new();
    for i in &items {
        if let Some(other) = outputs.insert(&i.output_dir, &i.input) {
            return Err(BatchError::Collision {
                output: i.output_dir.clone(),
                a: other.to_path_buf(),
                b: i.input.clone(),
            });
        }
    }
    Ok(items)
}

fn item(input: PathBuf, name: String, output: &Path, root: PathBuf) -> BatchItem {
    let rel = Path::new(&name);
    let stem = rel.file_stem().map(PathBuf::from).unwrap_or_default();
    let output_dir = match rel.parent() {
        Some(p) => output.join(p).join(stem),
        None => output.join(stem),
    };
    BatchItem {
        input,
        name,
        output_dir,
        root,
    }
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.display().to_string())
}

fn parent(p: &Path) -> PathBuf {
    p.parent()
        .filter(|d| !d.as_os_str().is_empty())
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// One part of a batch split over several machines: `index` of `count`, 1-based.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This machine's part, 1..=count.
    pub index: u32,
    /// Number of parts.
    pub count: u32,
}

impl std::str::FromStr for Shard {
    type Err = String;

    /// Parses `i/n` with 1 <= i <= n.
    fn from_str(s: &str) -> Result<Self, String> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| format!("expected i/n (e.g. 2/8), got {s:?}"))?;
        let (i, n): (u32, u32) = match (i.trim().parse(), n.trim().parse()) {
            (Ok(i), Ok(n)) => (i, n),
            _ => return Err(format!("expected i/n with whole numbers, got {s:?}")),
        };
        if n == 0 || i == 0 || i > n {
            return Err(format!("expected 1 <= i <= n in i/n, got {s:?}"));
        }
        Ok(Shard { index: i, count: n })
    }
}

impl Shard {
    /// Whether the file named `name` belongs to this shard. Membership hashes
    /// the name alone, so it does not depend on the machine, the order of the
    /// arguments or which other files exist: adding a file to a library never
    /// moves the others to another shard.
    pub fn contains(&self, name: &str) -> bool {
        let h = blake3::hash(name.as_bytes());
        let v = u64::from_le_bytes(h.as_bytes()[..8].try_into().expect("8 bytes"));
        v % self.count as u64 == (self.index - 1) as u64
    }
}

/// Why one file of a batch failed.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// Its `aobake.toml` could not be used.
    #[error(transparent)]
    Settings(#[from] ProjectError),
    /// The bake failed.
    #[error(transparent)]
    Bake(#[from] BakeError),
    /// The bake succeeded but its stamp could not be written (its outputs were kept).
    #[error(transparent)]
    Stamp(#[from] StampError),
    /// The job baking it ended without an outcome (a panic).
    #[error("internal error: the job stopped")]
    JobStopped,
}

/// What happened to one file.
#[derive(Debug)]
pub enum FileStatus {
    /// Baked now.
    Baked(BakeReport),
    /// Outputs already up to date for these inputs and settings (the stamp matched).
    UpToDate,
    /// The bake failed; nothing of this file was kept.
    Failed(FileError),
    /// Not started or stopped by Ctrl-C.
    Cancelled,
}

impl FileStatus {
    /// `baked`, `up to date`, `failed` or `cancelled`.
    pub fn name(&self) -> &'static str {
        match self {
            FileStatus::Baked(_) => "baked",
            FileStatus::UpToDate => "up to date",
            FileStatus::Failed(_) => "failed",
            FileStatus::Cancelled => "cancelled",
        }
    }
}

/// The outcome of one file of a batch.
#[derive(Debug)]
pub struct FileOutcome {
    /// The file.
    pub item: BatchItem,
    /// What happened.
    pub status: FileStatus,
    /// Wall time spent on it.
    pub time: Duration,
    /// The settings it was baked (or checked) with; `None` if they could not be resolved.
    pub config: Option<BakeConfig>,
}

/// Batch options.
#[derive(Clone, Copy, Debug)]
pub struct BatchOptions {
    /// Files baked at the same time (each bake still uses every core for its occlusion stage). Default 1.
    pub jobs: usize,
    /// Bake even when the stamp says the outputs are up to date. Default false.
    pub force: bool,
}

impl Default for BatchOptions {
    fn default() -> Self {
        BatchOptions {
            jobs: 1,
            force: false,
        }
    }
}

/// Receives batch-level progress; `worker(j)` gives job j's per-stage progress.
pub trait BatchProgress: Sync {
    /// Job `job` starts `item`.
    fn file_started(&self, job: usize, item: &BatchItem);
    /// Job `job` is done with `outcome`.
    fn file_finished(&self, job: usize, outcome: &FileOutcome);
    /// Stage progress of job `job`.
    fn worker(&self, job: usize) -> &dyn Progress;
}

/// Bakes every item on `options.jobs` threads, in order of the list.
/// `configure` resolves an item's settings (command line, `aobake.toml`).
/// The outcomes come back in the order of `items`.
pub fn run(
    items: &[BatchItem],
    configure: &(dyn Fn(&BatchItem) -> Result<BakeConfig, ProjectError> + Sync),
    evaluator: &Evaluator,
    options: BatchOptions,
    progress: &dyn BatchProgress,
) -> Vec<FileOutcome> {
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<FileOutcome>>> =
        Mutex::new((0..items.len()).map(|_| None).collect());
    let jobs = options.jobs.clamp(1, items.len().max(1));
    std::thread::scope(|s| {
        for job in 0..jobs {
            let (next, results) = (&next, &results);
            s.spawn(move || loop {
                let k = next.fetch_add(1, Ordering::SeqCst);
                let Some(item) = items.get(k) else { break };
                let outcome = if crate::cancel::requested() {
                    FileOutcome {
                        item: item.clone(),
                        status: FileStatus::Cancelled,
                        time: Duration::ZERO,
                        config: None,
                    }
                } else {
                    progress.file_started(job, item);
                    let o = bake_one(item, configure, evaluator, options, progress.worker(job));
                    progress.file_finished(job, &o);
                    o
                };
                if let Ok(mut r) = results.lock() {
                    r[k] = Some(outcome);
                }
            });
        }
    });
    let results = results.into_inner().unwrap_or_else(|p| p.into_inner());
    results
        .into_iter()
        .zip(items)
        .map(|(o, item)| {
            o.unwrap_or_else(|| FileOutcome {
                item: item.clone(),
                status: FileStatus::Failed(FileError::JobStopped),
                time: Duration::ZERO,
                config: None,
            })
        })
        .collect()
}

fn bake_one(
    item: &BatchItem,
    configure: &(dyn Fn(&BatchItem) -> Result<BakeConfig, ProjectError> + Sync),
    evaluator: &Evaluator,
    options: BatchOptions,
    progress: &dyn Progress,
) -> FileOutcome {
    let started = Instant::now();
    let done = |status, config| FileOutcome {
        item: item.clone(),
        status,
        time: started.elapsed(),
        config,
    };
    let config = match configure(item) {
        Ok(c) => c,
        Err(e) => return done(FileStatus::Failed(e.into()), None),
    };
    // An unreadable input gets no key: the bake then fails with the loader's message.
    let key = stamp::key(&config, evaluator).ok();
    if let Some(k) = &key {
        if !options.force && stamp::is_fresh(&config, k) {
            return done(FileStatus::UpToDate, Some(config));
        }
    }
    match bake_with(&config, evaluator, progress) {
        Ok(mut report) => {
            let Some(k) = key else {
                return done(FileStatus::Baked(report), Some(config));
            };
            match stamp::write(&config, &k, &report.files) {
                Ok(path) => {
                    report.files.push(path);
                    done(FileStatus::Baked(report), Some(config))
                }
                Err(e) => done(FileStatus::Failed(e.into()), Some(config)),
            }
        }
        Err(BakeError::Cancelled) => done(FileStatus::Cancelled, Some(config)),
        Err(e) => done(FileStatus::Failed(e.into()), Some(config)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_parses_and_partitions() {
        assert_eq!("2/8".parse(), Ok(Shard { index: 2, count: 8 }));
        for bad in ["0/3", "4/3", "1/0", "x/2", "3"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
        let names: Vec<String> = (0..200).map(|i| format!("lib/asset_{i}.glb")).collect();
        let shards: Vec<Shard> = (1..=4).map(|i| Shard { index: i, count: 4 }).collect();
        let mut sizes = [0usize; 4];
        for n in &names {
            let owners: Vec<usize> = (0..4).filter(|&s| shards[s].contains(n)).collect();
            assert_eq!(owners.len(), 1, "{n} must be in exactly one shard");
            sizes[owners[0]] += 1;
        }
        // 200 names over 4 shards: a fair hash leaves none nearly empty.
        assert!(sizes.iter().all(|&s| s > 25), "{sizes:?}");
    }

    #[test]
    fn discovery_layout_and_filters() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("lib");
        std::fs::create_dir_all(root.join("props/.cache")).unwrap();
        std::fs::create_dir_all(root.join("out")).unwrap();
        for f in [
            "a.glb",
            "props/b.gltf",
            "props/b.bin",
            "props/c.baked.glb",
            "props/.cache/d.glb",
            "out/e.glb",
        ] {
            std::fs::write(root.join(f), b"x").unwrap();
        }
        let out = root.join("out");
        let items = discover(std::slice::from_ref(&root), &out).unwrap();
        let names: Vec<&str> = items.iter().map(|i| i.name.as_str()).collect();
        assert_eq!(names, ["a.glb", "props/b.gltf"]);
        assert_eq!(items[1].output_dir, out.join("props").join("b"));
        // One file: outputs straight into the output folder.
        let one = discover(&[root.join("a.glb")], &out).unwrap();
        assert_eq!(one[0].output_dir, out);
        // Two files with one stem collide.
        std::fs::write(root.join("props/a.glb"), b"x").unwrap();
        let err = discover(&[root.join("a.glb"), root.join("props/a.glb")], &out);
        assert!(matches!(err, Err(BatchError::Collision { .. })), "{err:?}");
        // A file also found through its directory is baked once.
        let both = discover(&[root.clone(), root.join("a.glb")], &out);
        assert!(both.is_ok_and(|v| v.iter().filter(|i| i.name == "a.glb").count() == 1));
        let empty = dir.path().join("empty");
        std::fs::create_dir_all(&empty).unwrap();
        assert!(matches!(
            discover(&[empty], &out),
            Err(BatchError::Empty(_))
        ));
    }
}
