//! Opening an FMU: a `.fmu` zip (extracted into a temporary folder that
//! lives as long as the [`FmuArchive`]) or an already unzipped folder.

use crate::error::{error, fail, Context, Result};
use model_description::ModelDescription;
use std::path::{Path, PathBuf};

/// An opened FMU: its folder and its parsed model description.
pub struct FmuArchive {
    /// Keeps the extraction folder alive; `None` for an unzipped folder.
    _temp: Option<Extracted>,
    pub dir: PathBuf,
    /// The FMI 2.0 description, or an FMI 3.0 one's scalar view.
    pub description: ModelDescription,
    /// An FMI 3.0 FMU's own description.
    pub fmi3: Option<model_description::fmi3::ModelDescription3>,
    /// FMI 3.0 variables the view leaves out, with the reason.
    pub excluded: Vec<model_description::Excluded>,
}

/// An extraction folder, removed when dropped and listed until then, so
/// that a process that must exit at once can still remove it
/// ([`remove_extractions`]).
struct Extracted(Option<tempfile::TempDir>);

impl Extracted {
    fn path(&self) -> &Path {
        self.0.as_ref().expect("until dropped").path()
    }
}

impl Drop for Extracted {
    fn drop(&mut self) {
        // Removed first, unlisted after: an exit at once in between (a
        // second Ctrl-C while a run winds down) finds it still listed.
        if let Some(t) = self.0.take() {
            let dir = t.path().to_path_buf();
            let _ = t.close();
            live(|l| l.retain(|d| *d != dir));
        }
    }
}

/// The extraction folders that exist now.
static LIVE: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

fn live(f: impl FnOnce(&mut Vec<PathBuf>)) {
    let mut l = LIVE.lock().unwrap_or_else(|p| p.into_inner());
    f(&mut l)
}

/// Remove every extraction folder this process still has, for an exit
/// that runs no destructors (`std::process::exit` after a timeout or a
/// second Ctrl-C). The FMUs loaded from them stay mapped; nothing opens
/// their files again.
pub fn remove_extractions() {
    live(|l| {
        for d in l.drain(..) {
            let _ = std::fs::remove_dir_all(d);
        }
    })
}

/// Parse a description of either version: FMI 2.0 as it is, FMI 3.0 as its
/// own description, its scalar view and what the view leaves out (an FMI
/// 3.0 FMU with clocks or only Scheduled Execution is refused).
pub fn parse_any(
    xml: &str,
) -> Result<(
    ModelDescription,
    Option<model_description::fmi3::ModelDescription3>,
    Vec<model_description::Excluded>,
)> {
    let version = xml
        .find("fmiVersion")
        .and_then(|i| xml[i..].split(['"', '\'']).nth(1))
        .unwrap_or("");
    let (mut md, md3, excluded) = if version.starts_with('3') {
        let md3 = model_description::from_xml3(xml).map_err(|e| error!(Fmu, "{e}"))?;
        check_supported3(&md3)?;
        let view = md3.scalar_view();
        (view.description, Some(md3), view.excluded)
    } else {
        let md = model_description::from_xml(xml).map_err(|e| error!(Fmu, "{e}"))?;
        (md, None, Vec::new())
    };
    // Units, bounds and enumeration items a variable takes from its declared
    // type: without them headers, the unit check and item names miss them.
    let problems = md.apply_declared_types();
    if !problems.is_empty() {
        fail!(
            Fmu,
            "{}: malformed TypeDefinitions: {}",
            md.model_name,
            problems.join("; ")
        );
    }
    Ok((md, md3, excluded))
}

impl FmuArchive {
    /// Open `path` (a `.fmu` file or a folder with `modelDescription.xml`).
    pub fn open(path: &Path) -> Result<FmuArchive> {
        let meta = std::fs::metadata(path)
            .with_context(|| format!("cannot open FMU {}", path.display()))?;
        let (temp, dir) = if meta.is_dir() {
            (None, path.to_path_buf())
        } else {
            let temp = tempfile::Builder::new().prefix("harness-fmu-").tempdir()?;
            let dir = temp.path().to_path_buf();
            live(|l| l.push(dir.clone()));
            let temp = Extracted(Some(temp));
            extract(path, temp.path())?;
            (Some(temp), dir)
        };
        let md_path = dir.join("modelDescription.xml");
        let xml = std::fs::read_to_string(&md_path)
            .with_context(|| format!("{}: no modelDescription.xml in the FMU", path.display()))?;
        let (description, fmi3, excluded) = parse_any(&xml)
            .with_context(|| format!("{}: cannot read modelDescription.xml", path.display()))?;
        Ok(FmuArchive {
            _temp: temp,
            dir,
            description,
            fmi3,
            excluded,
        })
    }
}

/// Opened FMUs shared by the runs of one process (a sweep): each FMU is
/// extracted once, not once per run. Dropping the cache removes the
/// extraction folders that no run still uses.
#[derive(Default)]
pub struct ArchiveCache {
    opened: std::sync::Mutex<std::collections::HashMap<PathBuf, std::sync::Arc<FmuArchive>>>,
}

impl ArchiveCache {
    /// The FMU at `path`, opened on first use.
    pub fn open(&self, path: &Path) -> Result<std::sync::Arc<FmuArchive>> {
        if let Some(a) = self.opened.lock().ok().and_then(|m| m.get(path).cloned()) {
            return Ok(a);
        }
        let a = std::sync::Arc::new(FmuArchive::open(path)?);
        if let Ok(mut m) = self.opened.lock() {
            m.entry(path.to_path_buf()).or_insert_with(|| a.clone());
        }
        Ok(a)
    }
}

/// Only the model description of an FMU (a `.fmu` file or a folder),
/// without extracting anything else.
pub fn read_description(path: &Path) -> Result<ModelDescription> {
    let xml = read_description_text(path)?;
    parse_any(&xml)
        .map(|(md, _, _)| md)
        .with_context(|| format!("{}: cannot read modelDescription.xml", path.display()))
}

/// The largest `modelDescription.xml` read from a zip (a description of
/// a million variables is about 300 MB).
const MAX_DESCRIPTION_BYTES: u64 = 1 << 30;

/// The text of an FMU's `modelDescription.xml` (any FMI version).
pub fn read_description_text(path: &Path) -> Result<String> {
    Ok(if path.is_dir() {
        std::fs::read_to_string(path.join("modelDescription.xml"))
            .with_context(|| format!("{}: no modelDescription.xml in the FMU", path.display()))?
    } else {
        let file = std::fs::File::open(path)
            .with_context(|| format!("cannot open FMU {}", path.display()))?;
        let mut zip = zip::ZipArchive::new(file)
            .with_context(|| format!("{} is not a valid zip archive", path.display()))?;
        let mut entry = zip
            .by_name("modelDescription.xml")
            .with_context(|| format!("{}: no modelDescription.xml in the FMU", path.display()))?;
        let mut xml = String::new();
        std::io::Read::read_to_string(
            &mut std::io::Read::take(&mut entry, MAX_DESCRIPTION_BYTES),
            &mut xml,
        )
        .with_context(|| format!("{}: cannot read modelDescription.xml", path.display()))?;
        xml
    })
}

/// The most an FMU may unpack to (all entries together). Real FMUs are a
/// few MB to a few hundred; a zip bomb (a few KB that inflate to terabytes)
/// would fill the disk of the temporary folder before anything runs.
pub const MAX_EXTRACTED_BYTES: u64 = 4 << 30;

/// The most entries an FMU may have.
pub const MAX_ENTRIES: usize = 100_000;

/// Extract a zip, refusing entries that would land outside `dest`
/// (absolute paths, `..`), symbolic links, and archives that declare or
/// inflate to more than [`MAX_EXTRACTED_BYTES`] (the actual bytes are
/// counted, so a lying size field does not get past the limit).
pub fn extract(zip_path: &Path, dest: &Path) -> Result<()> {
    extract_limited(zip_path, dest, MAX_EXTRACTED_BYTES)
}

/// [`extract`] with the size limit given (for the tests).
pub fn extract_limited(zip_path: &Path, dest: &Path, limit: u64) -> Result<()> {
    let file = std::fs::File::open(zip_path)?;
    let mut zip = zip::ZipArchive::new(file)
        .with_context(|| format!("{} is not a valid zip archive", zip_path.display()))?;
    let too_big = |what: &str, n: u64| {
        error!(
            Fmu,
            "{}: the FMU {what} {n} bytes, more than the {limit} bytes the master extracts \
             (a damaged archive or a zip bomb)",
            zip_path.display()
        )
    };
    if zip.len() > MAX_ENTRIES {
        fail!(
            Fmu,
            "{}: the FMU has {} entries, more than the {MAX_ENTRIES} the master extracts",
            zip_path.display(),
            zip.len()
        );
    }
    let mut declared: u64 = 0;
    for i in 0..zip.len() {
        let size = zip.by_index_raw(i)?.size();
        declared = declared.saturating_add(size);
    }
    if declared > limit {
        return Err(too_big("declares", declared));
    }
    let mut written: u64 = 0;
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i)?;
        let Some(rel) = entry.enclosed_name() else {
            fail!(
                Fmu,
                "{}: entry {:?} would be written outside the FMU folder",
                zip_path.display(),
                entry.name()
            );
        };
        if entry.is_symlink() {
            fail!(
                Fmu,
                "{}: entry {:?} is a symbolic link; refused",
                zip_path.display(),
                entry.name()
            );
        }
        let out = dest.join(rel);
        if entry.is_dir() {
            std::fs::create_dir_all(&out)?;
            continue;
        }
        if let Some(parent) = out.parent() {
            std::fs::create_dir_all(parent)?;
        }
        let mut f = std::fs::File::create(&out)?;
        // One byte more than what is left: reaching it means the entry
        // inflates past the limit, whatever its header says.
        let left = limit - written;
        let n = std::io::copy(&mut std::io::Read::take(&mut entry, left + 1), &mut f)
            .with_context(|| {
                format!("{}: cannot extract {:?}", zip_path.display(), entry.name())
            })?;
        if n > left {
            return Err(too_big("inflates to more than", limit));
        }
        written += n;
    }
    Ok(())
}

/// Refuse what the master does not support in an FMI 3.0 description:
/// Scheduled Execution only, clocks.
fn check_supported3(md: &model_description::fmi3::ModelDescription3) -> Result<()> {
    if md.co_simulation.is_none() && md.model_exchange.is_none() {
        if md.scheduled_execution.is_some() {
            fail!(
                Fmu,
                "{}: the FMU offers only FMI 3.0 Scheduled Execution, which the master does not support \
                 (it runs Co-Simulation and Model Exchange)",
                md.model_name
            );
        }
        fail!(
            Fmu,
            "{}: the FMU has neither a Co-Simulation nor a Model Exchange interface",
            md.model_name
        );
    }
    if let Some(clock) = md
        .variables()
        .iter()
        .find(|v| matches!(v, model_description::fmi3::Variable3::Clock(_)))
    {
        fail!(
            Fmu,
            "{}: the FMU has FMI 3.0 clocks (variable {:?}), which the master does not support",
            md.model_name,
            clock.name()
        );
    }
    Ok(())
}
