//! The recorded table: rows of Reals and of Integers/Booleans in flat buffers reserved for the
//! whole run (no allocation per row), written as CSV.
//!
//! Reals are written with Rust's `{}` for f64: the shortest decimal digits that read back as
//! the same f64 (so a reader gets the recorded values exactly), in plain notation without an
//! exponent (`0.1`, `1874`, `0.0000015`); NaN as `NaN`, infinities as `inf` and `-inf`, which
//! pandas, numpy and Python's `float` read. Integers and Booleans (0/1) are written as integers.

use std::fmt::Write as _;
use std::io::{self, BufWriter, Write};
use std::path::Path;

use crate::Error;

/// Where a column's values are in a row.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// Index into the row's Reals.
    Real(usize),
    /// Index into the row's Integers and Booleans (written as integers, Booleans 0/1).
    Integer(usize),
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Column {
    pub name: String,
    pub source: Source,
}

impl Column {
    pub fn real(name: &str, index: usize) -> Column {
        Column {
            name: name.to_owned(),
            source: Source::Real(index),
        }
    }

    pub fn integer(name: &str, index: usize) -> Column {
        Column {
            name: name.to_owned(),
            source: Source::Integer(index),
        }
    }
}

#[derive(Debug)]
pub struct Table {
    columns: Vec<Column>,
    n_real: usize,
    n_int: usize,
    reals: Vec<f64>,
    ints: Vec<i32>,
}

impl Table {
    /// A table whose rows hold `n_real` Reals and `n_int` integers, with room for `capacity`
    /// rows.
    pub fn new(columns: Vec<Column>, n_real: usize, n_int: usize, capacity: usize) -> Table {
        Table {
            columns,
            n_real,
            n_int,
            reals: Vec::with_capacity(n_real * capacity),
            ints: Vec::with_capacity(n_int * capacity),
        }
    }

    pub fn columns(&self) -> &[Column] {
        &self.columns
    }

    pub fn rows(&self) -> usize {
        self.reals.len().checked_div(self.n_real).unwrap_or(0)
    }

    /// Appends one row from the concatenation of `reals` and of `ints`.
    #[inline]
    pub fn push_row(&mut self, reals: &[&[f64]], ints: &[&[i32]]) {
        for part in reals {
            self.reals.extend_from_slice(part);
        }
        for part in ints {
            self.ints.extend_from_slice(part);
        }
        debug_assert_eq!(self.reals.len() % self.n_real.max(1), 0);
        debug_assert_eq!(self.ints.len() % self.n_int.max(1), 0);
    }

    /// The values of column `name` as f64, row by row.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let column = self.columns.iter().find(|c| c.name == name)?;
        Some(
            (0..self.rows())
                .map(|r| match column.source {
                    Source::Real(i) => self.reals[r * self.n_real + i],
                    Source::Integer(i) => f64::from(self.ints[r * self.n_int + i]),
                })
                .collect(),
        )
    }

    /// Writes the header and the rows.
    pub fn write_csv(&self, out: &mut dyn Write) -> io::Result<()> {
        let mut line = String::with_capacity(32 * self.columns.len());
        for (i, c) in self.columns.iter().enumerate() {
            if i > 0 {
                line.push(',');
            }
            line.push_str(&c.name);
        }
        line.push('\n');
        out.write_all(line.as_bytes())?;
        for r in 0..self.rows() {
            line.clear();
            let reals = &self.reals[r * self.n_real..(r + 1) * self.n_real];
            let ints = &self.ints[r * self.n_int..(r + 1) * self.n_int];
            for (i, c) in self.columns.iter().enumerate() {
                if i > 0 {
                    line.push(',');
                }
                // Writing into a String cannot fail.
                let _ = match c.source {
                    Source::Real(j) => write!(line, "{}", reals[j]),
                    Source::Integer(j) => write!(line, "{}", ints[j]),
                };
            }
            line.push('\n');
            out.write_all(line.as_bytes())?;
        }
        Ok(())
    }
}

/// Writes `path` through `path.tmp`, renamed into place when complete.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> Result<(), Error> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    let result = (|| -> io::Result<()> {
        let mut file = BufWriter::with_capacity(1 << 16, std::fs::File::create(&tmp)?);
        write(&mut file)?;
        drop(file.into_inner().map_err(|e| e.into_error())?);
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::Usage(format!("cannot write {}: {e}", path.display()))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_and_csv() {
        let columns = vec![
            Column::real("time", 0),
            Column::integer("gear", 0),
            Column::real("v", 1),
        ];
        let mut t = Table::new(columns, 2, 1, 2);
        t.push_row(&[&[0.0], &[1.5e-5]], &[&[3]]);
        t.push_row(&[&[0.1], &[2.0 / 3.0]], &[&[-1]]);
        t.push_row(&[&[0.2], &[f64::NAN]], &[&[0]]);
        assert_eq!(t.rows(), 3);
        assert_eq!(t.column("gear").unwrap(), vec![3.0, -1.0, 0.0]);
        let mut out = Vec::new();
        t.write_csv(&mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert_eq!(
            text,
            "time,gear,v\n0,3,0.000015\n0.1,-1,0.6666666666666666\n0.2,0,NaN\n"
        );
        // Every Real reads back as the recorded f64.
        let v: Vec<f64> = text
            .lines()
            .skip(1)
            .map(|l| l.rsplit(',').next().unwrap().parse().unwrap())
            .collect();
        assert_eq!(v[..2], [1.5e-5, 2.0 / 3.0]);
        assert!(v[2].is_nan());
    }
}
