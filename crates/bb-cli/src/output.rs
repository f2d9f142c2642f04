//! Writers: CSV of a run, and all-or-nothing file output.

use anyhow::Context;
use bb_core::sim::SimResponse;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The trajectory as CSV: t, x_ref, u, u_applied, states..., theta, mode.
pub fn trajectory_csv(r: &SimResponse) -> String {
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
    for i in 0..r.time.len() {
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
    }
    s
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
