//! Writers: CSV of a run, and all-or-nothing file output.

use anyhow::Context;
use bb_core::sim::SimResponse;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The trajectory as CSV, written row by row to `w`: t, x_ref, u, u_applied, states...,
/// theta, mode, then the law's signals.
pub fn write_trajectory_csv(w: &mut impl std::io::Write, r: &SimResponse) -> std::io::Result<()> {
    let mut s = String::from("t,x_ref,u,u_applied");
    for n in &r.state_names {
        s.push(',');
        s.push_str(n);
    }
    s.push_str(",theta,mode");
    for n in &r.signal_names {
        s.push(',');
        s.push_str(n);
    }
    s.push('\n');
    w.write_all(s.as_bytes())?;
    for i in 0..r.time.len() {
        s.clear();
        let _ = write!(
            s,
            "{},{},{},{}",
            r.time[i], r.reference[i], r.inputs[i], r.applied[i]
        );
        for st in &r.states {
            let _ = write!(s, ",{}", st[i]);
        }
        let _ = write!(s, ",{},{}", r.theta[i], r.modes[i]);
        for sig in &r.signals {
            let _ = write!(s, ",{}", sig[i]);
        }
        s.push('\n');
        w.write_all(s.as_bytes())?;
    }
    Ok(())
}

/// [`write_all_or_nothing`], with outputs already streamed into temporary files next to their
/// paths: every output is renamed onto its path only once all are written.
pub fn write_all_or_nothing_streamed(
    streamed: Vec<(tempfile::NamedTempFile, PathBuf)>,
    files: &[(PathBuf, Vec<u8>)],
) -> anyhow::Result<()> {
    let mut temps = streamed;
    for (path, bytes) in files {
        let mut tmp = temp_next_to(path)?;
        tmp.write_all(bytes)
            .with_context(|| format!("cannot write {}", path.display()))?;
        temps.push((tmp, path.clone()));
    }
    for (tmp, path) in temps {
        persist(tmp, &path)?;
    }
    Ok(())
}

/// A temporary file in the folder of `path` (created if missing), to be renamed onto it.
pub fn temp_next_to(path: &Path) -> anyhow::Result<tempfile::NamedTempFile> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    tempfile::NamedTempFile::new_in(&dir)
        .with_context(|| format!("cannot write into {}", dir.display()))
}

/// Rename a finished temporary file onto `path`, as an ordinary (not private) file.
pub fn persist(tmp: tempfile::NamedTempFile, path: &Path) -> anyhow::Result<()> {
    let file = tmp
        .persist(path)
        .with_context(|| format!("cannot write {}", path.display()))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let _ = file.set_permissions(std::fs::Permissions::from_mode(0o644));
    }
    #[cfg(not(unix))]
    let _ = file;
    Ok(())
}

/// Write every file, or none: each goes to a temporary file next to its destination, and
/// the temporaries are renamed only once all of them are written.
pub fn write_all_or_nothing(files: &[(PathBuf, Vec<u8>)]) -> anyhow::Result<()> {
    let mut temps = Vec::new();
    for (path, bytes) in files {
        let mut tmp = temp_next_to(path)?;
        tmp.write_all(bytes)
            .with_context(|| format!("cannot write {}", path.display()))?;
        temps.push((tmp, path));
    }
    for (tmp, path) in temps {
        persist(tmp, path)?;
    }
    Ok(())
}

/// The file a path names, for comparing paths: the canonical path of the file, or of its
/// folder joined with its name when the file does not exist yet.
fn identity(path: &Path) -> PathBuf {
    if let Ok(c) = path.canonicalize() {
        return c;
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    match (dir.canonicalize(), path.file_name()) {
        (Ok(d), Some(n)) => d.join(n),
        _ => path.to_path_buf(),
    }
}

/// Checked before any work: no output is an input or another output, none is a folder, and
/// every output's folder is writable (a temporary file is created there and removed).
/// `inputs` and `outputs` are (option or role, path) pairs, named in the error.
pub fn check_outputs(inputs: &[(&str, &Path)], outputs: &[(&str, &Path)]) -> anyhow::Result<()> {
    for (i, (name, p)) in outputs.iter().enumerate() {
        if *name == "--plot" {
            figure_format(name, p)?;
        }
        if p.is_dir() {
            anyhow::bail!("{name} {}: is a folder, not a file", p.display());
        }
        let id = identity(p);
        for (input, q) in inputs {
            if identity(q) == id {
                anyhow::bail!(
                    "{name} {}: is the {input} itself; refusing to overwrite an input",
                    p.display()
                );
            }
        }
        for (other, q) in &outputs[..i] {
            if identity(q) == id {
                anyhow::bail!(
                    "{other} and {name} both name {}: each output needs a file of its own",
                    p.display()
                );
            }
        }
        // Writable (a folder that does not exist yet is created when the outputs are written).
        let dir = match p.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if dir.is_dir() {
            tempfile::NamedTempFile::new_in(&dir).with_context(|| {
                format!(
                    "{name} {}: cannot write into {}",
                    p.display(),
                    dir.display()
                )
            })?;
        }
    }
    Ok(())
}

/// The image format a figure's file name asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FigureFormat {
    /// `.svg`: the vector drawing.
    Svg,
    /// `.png`: the drawing rasterised at twice its size (about 190 dpi).
    Png,
}

/// The format of figure `p` from its extension: `.svg` or `.png`, anything else refused.
pub fn figure_format(name: &str, p: &Path) -> anyhow::Result<FigureFormat> {
    match p
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("svg") => Ok(FigureFormat::Svg),
        Some("png") => Ok(FigureFormat::Png),
        other => anyhow::bail!(
            "{name} {}: a figure is written as .svg or .png{}",
            p.display(),
            other.map(|e| format!(", not .{e}")).unwrap_or_default()
        ),
    }
}

/// A figure drawn as SVG, in the format its file name asks for: the SVG itself, or a PNG
/// rasterised by resvg with the system's fonts (an error when the machine has none, as the
/// labels would be lost).
pub fn figure(p: &Path, svg: String) -> anyhow::Result<Vec<u8>> {
    match figure_format("figure", p)? {
        FigureFormat::Svg => Ok(svg.into_bytes()),
        FigureFormat::Png => {
            svg_to_png(&svg).with_context(|| format!("{}: cannot draw the PNG", p.display()))
        }
    }
}

/// Rasterise an SVG at twice its size.
pub fn svg_to_png(svg: &str) -> anyhow::Result<Vec<u8>> {
    use resvg::{tiny_skia, usvg};
    let mut opt = usvg::Options::default();
    let db = opt.fontdb_mut();
    db.load_system_fonts();
    // The figures ask for the generic "sans-serif": map it to a sans face the machine has.
    let families: Vec<String> = db
        .faces()
        .flat_map(|f| f.families.iter().map(|(n, _)| n.clone()))
        .collect();
    let pick = [
        "DejaVu Sans",
        "Liberation Sans",
        "Arial",
        "Helvetica",
        "Noto Sans",
    ]
    .iter()
    .map(|s| s.to_string())
    .find(|s| families.contains(s))
    .or_else(|| {
        families
            .iter()
            .find(|f| f.contains("Sans") && !f.contains("Mono"))
            .cloned()
    })
    .or_else(|| families.first().cloned());
    match pick {
        Some(f) => db.set_sans_serif_family(f),
        None => anyhow::bail!(
            "no system font found for the labels (install one, e.g. DejaVu, or write .svg)"
        ),
    }
    let tree = usvg::Tree::from_str(svg, &opt)?;
    let scale = 2.0f32;
    let size = tree.size();
    let (w, h) = (
        ((size.width() * scale).ceil() as u32).max(1),
        ((size.height() * scale).ceil() as u32).max(1),
    );
    let mut pixmap = tiny_skia::Pixmap::new(w, h)
        .ok_or_else(|| anyhow::anyhow!("a {w} x {h} image cannot be allocated"))?;
    pixmap.fill(tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        tiny_skia::Transform::from_scale(scale, scale),
        &mut pixmap.as_mut(),
    );
    Ok(pixmap.encode_png()?)
}
