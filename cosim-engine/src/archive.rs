//! Opening an FMU: a `.fmu` zip (extracted into a temporary folder that
//! lives as long as the [`FmuArchive`]) or an already unzipped folder.

use crate::error::{error, fail, Context, Result};
use model_description::ModelDescription;
use std::path::{Path, PathBuf};

/// An opened FMU: its folder and its parsed model description.
pub struct FmuArchive {
    /// Keeps the extraction folder alive; `None` for an unzipped folder.
    _temp: Option<tempfile::TempDir>,
    pub dir: PathBuf,
    /// The FMI 2.0 description, or an FMI 3.0 one's scalar view.
    pub description: ModelDescription,
    /// An FMI 3.0 FMU's own description.
    pub fmi3: Option<model_description::fmi3::ModelDescription3>,
    /// FMI 3.0 variables the view leaves out, with the reason.
    pub excluded: Vec<model_description::Excluded>,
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
    if version.starts_with('3') {
        let md3 = model_description::from_xml3(xml).map_err(|e| error!(Fmu, "{e}"))?;
        crate::import3::check_supported(&md3)?;
        let view = md3.scalar_view();
        Ok((view.description, Some(md3), view.excluded))
    } else {
        let md = model_description::from_xml(xml).map_err(|e| error!(Fmu, "{e}"))?;
        Ok((md, None, Vec::new()))
    }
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
            extract(path, temp.path())?;
            let dir = temp.path().to_path_buf();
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
        std::io::Read::read_to_string(&mut entry, &mut xml)
            .with_context(|| format!("{}: cannot read modelDescription.xml", path.display()))?;
        xml
    })
}

/// Extract a zip, refusing entries that would land outside `dest`
/// (absolute paths, `..`) and symbolic links.
pub fn extract(zip_path: &Path, dest: &Path) -> Result<()> {
    let file = std::fs::File::open(zip_path)?;
    let mut zip = zip::ZipArchive::new(file)
        .with_context(|| format!("{} is not a valid zip archive", zip_path.display()))?;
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
        std::io::copy(&mut entry, &mut f).with_context(|| {
            format!("{}: cannot extract {:?}", zip_path.display(), entry.name())
        })?;
    }
    Ok(())
}
