//! Reading numeric CSV files (signal tables; measured logs build on the same reader).

use crate::error::{invalid, Error, Result};
use std::path::Path;

/// Read a CSV file with a header and two numeric columns (t, value). Times must increase.
pub fn read_two_columns(path: &Path) -> Result<(Vec<f64>, Vec<f64>)> {
    let name = path.display().to_string();
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|e| match e.into_kind() {
            csv::ErrorKind::Io(source) => Error::Io {
                path: name.clone(),
                source,
            },
            other => Error::Scenario(invalid(name.clone(), format!("{other:?}"))),
        })?;
    let mut t = Vec::new();
    let mut v = Vec::new();
    for (row, rec) in rdr.records().enumerate() {
        let line = row + 2;
        let rec =
            rec.map_err(|e| Error::Scenario(invalid(format!("{name}:{line}"), e.to_string())))?;
        if rec.len() < 2 {
            return Err(invalid(
                format!("{name}:{line}"),
                format!("expected 2 columns, got {}", rec.len()),
            )
            .into());
        }
        let mut vals = [0.0; 2];
        for (c, val) in vals.iter_mut().enumerate() {
            let cell = &rec[c];
            let x: f64 = cell.parse().map_err(|_| {
                invalid(
                    format!("{name}:{line}, column {}", c + 1),
                    format!("not a number: \"{cell}\""),
                )
            })?;
            if !x.is_finite() {
                return Err(invalid(
                    format!("{name}:{line}, column {}", c + 1),
                    format!("not finite: {cell}"),
                )
                .into());
            }
            *val = x;
        }
        if let Some(&last) = t.last() {
            if vals[0] <= last {
                return Err(invalid(
                    format!("{name}:{line}, column 1"),
                    format!("time {} does not increase (previous {last})", vals[0]),
                )
                .into());
            }
        }
        t.push(vals[0]);
        v.push(vals[1]);
    }
    if t.is_empty() {
        return Err(invalid(name, "no data rows").into());
    }
    Ok((t, v))
}
