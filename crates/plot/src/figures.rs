//! The figures directory, `DIR/figures/`, and which of its files stickslip drew: the
//! manifest `.stickslip-figures` lists each file it wrote with a hash of its bytes. A
//! file there that the manifest does not list, or that changed since it was drawn, is
//! the user's, and is never overwritten: the figure is skipped with a warning.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use stickslip_study::{StudyError, fnv1a, write_text};

use crate::PlotError;
use crate::figure::{Figure, render};

const MANIFEST: &str = ".stickslip-figures";

/// The figures directory of a study, open to draw into.
pub struct FigureDir {
    dir: PathBuf,
    /// File name -> FNV-1a of the bytes stickslip wrote.
    ours: BTreeMap<String, u64>,
    /// Files written, in order.
    pub written: Vec<PathBuf>,
    /// Figures not drawn because a file of the user's has their name.
    pub skipped: Vec<String>,
}

fn hash(path: &Path) -> Option<u64> {
    std::fs::read(path).ok().map(|b| fnv1a(&b))
}

impl FigureDir {
    /// Opens (creating) `dir` and reads its manifest.
    pub fn open(dir: PathBuf) -> Result<FigureDir, PlotError> {
        std::fs::create_dir_all(&dir).map_err(StudyError::io(&dir))?;
        let text = std::fs::read_to_string(dir.join(MANIFEST)).unwrap_or_default();
        let ours = text
            .lines()
            .filter_map(|l| {
                let (h, name) = l.split_once(' ')?;
                Some((name.to_string(), u64::from_str_radix(h, 16).ok()?))
            })
            .collect();
        Ok(FigureDir { dir, ours, written: Vec::new(), skipped: Vec::new() })
    }

    /// Whether the file `name` may be written: absent, or as stickslip left it.
    fn may_write(&self, name: &str) -> bool {
        let path = self.dir.join(name);
        !path.exists() || self.ours.get(name).is_some_and(|&h| hash(&path) == Some(h))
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
        for (name, file) in names.iter().zip(&files) {
            self.ours.insert(name.clone(), hash(file).unwrap_or_default());
        }
        self.written.extend(files);
        self.save()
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
        let stale: Vec<String> =
            self.ours.keys().filter(|n| !drawn.contains(n) && self.may_write(n)).cloned().collect();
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
        let text: String = self.ours.iter().map(|(name, h)| format!("{h:016x} {name}\n")).collect();
        write_text(&path, &text)?;
        Ok(())
    }
}
