//! The figures directory, `DIR/figures/`, and which of its files stickslip drew: the
//! manifest `.stickslip-figures` lists each file it wrote with a hash of its bytes. A
//! file there that the manifest does not list, or that changed since it was drawn, is
//! the user's, and is never overwritten: the figure is skipped with a warning. The same
//! holds for the report beside the directory and for every temporary name.

/// Whether `name` is a figure's file name (`<stem>.png` or `.svg`).
fn is_figure(name: &str) -> bool {
    name.ends_with(".png") || name.ends_with(".svg")
}

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use stickslip_study::{StudyError, fnv1a, write_text};

use crate::PlotError;
use crate::figure::{Figure, render};

const MANIFEST: &str = ".stickslip-figures";

/// The lock every drawing in the directory holds (a run's, `plot`'s, `report`'s).
const LOCK: &str = ".stickslip-figures.lock";

/// The report, beside figures/ (named in the manifest as `../report.html`).
pub const REPORT: &str = "../report.html";
/// The start of the names of figures drawn on request (`plot --sample I`: `sample-I`),
/// which a drawing of the study's own figures leaves in place.
pub const ON_REQUEST: &str = "sample-";

/// The figures directory of a study, open to draw into: locked for as long as it is
/// open (a second drawing waits), so two drawings never share a file.
pub struct FigureDir {
    dir: PathBuf,
    /// File name -> FNV-1a hashes of the bytes stickslip wrote (two while a new file
    /// replaces an old one: a kill between the rename and the manifest leaves either).
    ours: BTreeMap<String, Vec<u64>>,
    /// Files written, in order.
    pub written: Vec<PathBuf>,
    /// Figures not drawn because a file of the user's has their name.
    pub skipped: Vec<String>,
    _lock: std::fs::File,
}

fn hash(path: &Path) -> Option<u64> {
    std::fs::read(path).ok().map(|b| fnv1a(&b))
}

impl FigureDir {
    /// Opens (creating) `dir`, waits for its lock, reads its manifest and removes what
    /// a killed drawing left under a temporary name of ours.
    pub fn open(dir: PathBuf) -> Result<FigureDir, PlotError> {
        std::fs::create_dir_all(&dir).map_err(StudyError::io(&dir))?;
        let lock_path = dir.join(LOCK);
        let lock = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&lock_path)
            .map_err(StudyError::io(&lock_path))?;
        lock.lock().map_err(StudyError::io(&lock_path))?;
        let text = std::fs::read_to_string(dir.join(MANIFEST)).unwrap_or_default();
        let mut ours: BTreeMap<String, Vec<u64>> = BTreeMap::new();
        for l in text.lines() {
            if let Some((h, name)) = l.split_once(' ')
                && let Ok(h) = u64::from_str_radix(h, 16)
            {
                ours.entry(name.to_string()).or_default().push(h);
            }
        }
        for base in [dir.clone(), dir.join("..")] {
            if let Ok(entries) = std::fs::read_dir(&base) {
                for e in entries.flatten() {
                    let name = e.file_name().to_string_lossy().into_owned();
                    let known = |target: &str| {
                        let key = if base == dir { target.to_string() } else { format!("../{target}") };
                        ours.contains_key(&key) || target == MANIFEST || key == REPORT || is_figure(target)
                    };
                    if stickslip_study::is_temporary_of(&name, known) {
                        let _ = std::fs::remove_file(e.path());
                    }
                }
            }
        }
        Ok(FigureDir { dir, ours, written: Vec::new(), skipped: Vec::new(), _lock: lock })
    }

    /// Whether the file `name` may be written: absent, or as stickslip left it.
    fn may_write(&self, name: &str) -> bool {
        let path = self.dir.join(name);
        !path.exists() || self.ours.get(name).is_some_and(|h| hash(&path).is_some_and(|x| h.contains(&x)))
    }

    /// Renames the temporary files `files` (temporary, final) into place, recording them
    /// first: the manifest lists both the old and the new bytes of each name until the
    /// renames are done, so a kill at any point leaves files the manifest knows.
    fn commit(&mut self, files: &[(PathBuf, PathBuf)]) -> Result<(), PlotError> {
        let new = self.record(files)?;
        for (tmp, file) in files {
            std::fs::rename(tmp, file).map_err(StudyError::io(file))?;
        }
        self.settle(new)
    }

    /// The first step of [`FigureDir::commit`]: the new bytes of each file join the old
    /// ones in the manifest.
    fn record(&mut self, files: &[(PathBuf, PathBuf)]) -> Result<Vec<(String, u64)>, PlotError> {
        let new: Vec<(String, u64)> =
            files.iter().map(|(tmp, file)| (self.name(file), hash(tmp).unwrap_or_default())).collect();
        for (name, h) in &new {
            self.ours.entry(name.clone()).or_default().push(*h);
        }
        self.save()?;
        Ok(new)
    }

    /// The last step of [`FigureDir::commit`], once the files are in place: only their
    /// new bytes are listed.
    fn settle(&mut self, new: Vec<(String, u64)>) -> Result<(), PlotError> {
        for (name, h) in new {
            self.ours.insert(name, vec![h]);
        }
        self.save()
    }

    /// The manifest's name of a file in (or beside) the directory.
    fn name(&self, path: &Path) -> String {
        let file = path.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        if path.parent() == Some(self.dir.as_path()) { file } else { format!("../{file}") }
    }

    /// Draws `figure` as `<stem>.png` and `<stem>.svg`, unless a file of the user's has
    /// either name.
    pub fn draw(&mut self, figure: &impl Figure, stem: &str) -> Result<(), PlotError> {
        let names = [format!("{stem}.png"), format!("{stem}.svg")];
        if let Some(theirs) = names.iter().find(|n| !self.may_write(n)) {
            self.skipped.push(format!(
                "{} is not a figure stickslip drew (or was changed since): not overwritten; `{stem}` is not drawn",
                self.dir.join(theirs).display()
            ));
            return Ok(());
        }
        let files = render(figure, &self.dir.join(stem))?;
        self.commit(&files)?;
        self.written.extend(files.into_iter().map(|(_, file)| file));
        Ok(())
    }

    /// Writes the report `html` beside the directory, unless a report.html of the
    /// user's is there; returns where, or `None` with a warning in `skipped`.
    pub fn write_report(&mut self, html: &str) -> Result<Option<PathBuf>, PlotError> {
        let path = self.dir.join(REPORT);
        if !self.may_write(REPORT) {
            self.skipped.push(format!(
                "{} is not a report stickslip wrote (or was changed since): not overwritten",
                path.display()
            ));
            return Ok(None);
        }
        let (mut file, tmp) = stickslip_study::temporary(&path, "")?;
        std::io::Write::write_all(&mut file, html.as_bytes()).map_err(StudyError::io(&tmp))?;
        file.sync_all().map_err(StudyError::io(&tmp))?;
        self.commit(&[(tmp, path.clone())])?;
        Ok(Some(self.dir.parent().map_or(path.clone(), |d| d.join("report.html"))))
    }

    /// Removes the figures stickslip drew here before that this drawing did not draw
    /// again (a time series no longer kept, a facet of a grid that changed), where they
    /// are as it left them; a file of the user's stays.
    pub fn remove_undrawn(&mut self) -> Result<(), PlotError> {
        let drawn: Vec<String> = self
            .written
            .iter()
            .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
            .collect();
        let stale: Vec<String> = self
            .ours
            .keys()
            .filter(|n| {
                n.as_str() != REPORT && !n.starts_with(ON_REQUEST) && !drawn.contains(n) && self.may_write(n)
            })
            .cloned()
            .collect();
        for name in stale {
            let path = self.dir.join(&name);
            if path.exists() {
                std::fs::remove_file(&path).map_err(StudyError::io(&path))?;
            }
            self.ours.remove(&name);
        }
        self.save()
    }

    /// The SVG figures stickslip drew here, as it left them.
    pub fn svgs(&self) -> Vec<PathBuf> {
        self.ours
            .keys()
            .filter(|n| n.ends_with(".svg") && self.dir.join(n).exists() && self.may_write(n))
            .map(|n| self.dir.join(n))
            .collect()
    }

    fn save(&self) -> Result<(), PlotError> {
        let path = self.dir.join(MANIFEST);
        let text: String = self
            .ours
            .iter()
            .flat_map(|(name, hashes)| hashes.iter().map(move |h| format!("{h:016x} {name}\n")))
            .collect();
        write_text(&path, &text)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 28, defect 5: a kill between renaming a figure into place and saving the
    /// manifest left a figure that every later drawing took for the user's. Killed at
    /// either point of the commit now, the file at the name is one the manifest lists.
    #[test]
    fn a_drawing_killed_at_any_step_of_its_commit_leaves_figures_it_knows() {
        let dir = std::env::temp_dir().join(format!("stickslip-figures-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let file = dir.join("map.png");
        let draw = |bytes: &[u8]| {
            let (_, tmp) = stickslip_study::temporary(&file, ".png").unwrap();
            std::fs::write(&tmp, bytes).unwrap();
            vec![(tmp, file.clone())]
        };
        let mut figures = FigureDir::open(dir.clone()).unwrap();
        let first = draw(b"first");
        figures.commit(&first).unwrap();
        // Killed after the manifest has the new bytes, before the rename.
        let second = draw(b"second");
        figures.record(&second).unwrap();
        drop(figures);
        let mut figures = FigureDir::open(dir.clone()).unwrap();
        assert!(figures.may_write("map.png"), "the old figure is taken for the user's");
        // Killed after the rename, before the manifest drops the old bytes.
        let third = draw(b"third");
        figures.record(&third).unwrap();
        std::fs::rename(&third[0].0, &file).unwrap();
        drop(figures);
        let figures = FigureDir::open(dir.clone()).unwrap();
        assert!(figures.may_write("map.png"), "the new figure is taken for the user's");
        // The temporary file the first kill left is gone; a user's file stays theirs.
        assert!(!second[0].0.exists(), "a killed drawing's temporary file is left");
        std::fs::write(&file, b"mine").unwrap();
        assert!(!figures.may_write("map.png"));
        drop(figures);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
