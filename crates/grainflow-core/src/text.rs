//! Text tables for the exchange formats (LAMMPS data and dump files): columns of
//! integers and floats written as rows, each float in its shortest representation that
//! reads back to the same number (`zmij`: the value Python's `repr` gives, though not
//! always its text: `0.00001` where Python writes `1e-05`). Rows are formatted per
//! block in parallel and joined in order.
use crate::error::{Error, Result};
use rayon::prelude::*;

/// One column of a table.
#[derive(Debug, Clone, Copy)]
pub enum Column<'a> {
    /// Integers, written in decimal.
    Int(&'a [i64]),
    /// Floats, written in the shortest form that reads back the same.
    Float(&'a [f64]),
}

impl Column<'_> {
    fn len(&self) -> usize {
        match self {
            Column::Int(v) => v.len(),
            Column::Float(v) => v.len(),
        }
    }
}

/// Bytes of one block's buffer in [`format_rows`] at most: the buffer is sized for the
/// longest text of its rows ([`MAX_VALUE`] per value), so it never grows, and stays
/// under the 1 MiB from which the allocator keeps freed blocks for reuse
/// (`mem::HugeAlloc`). A dump of 1e6 particles in blocks of 1.8 MB freed about 120 of
/// them, which pushed the contact snapshot's blocks out of that cache.
const BLOCK_BYTES: usize = 512 << 10;

/// The longest text of one value with its separator: an `i64` takes at most 20 bytes,
/// a float at most 24 (`-1.2345678901234567e-308`).
const MAX_VALUE: usize = 25;

/// The rows of `cols` as text, in consecutive pieces (blocks of rows, for a caller to
/// copy into its own buffer or file: no buffer of the whole text here): the values of a
/// row separated by one space, each row ending in a newline. Every column must have the
/// same length. A float that is not finite is written `nan`, `inf` or `-inf` (as
/// Python writes it).
pub fn format_rows(cols: &[Column<'_>]) -> Result<Vec<Vec<u8>>> {
    let n = cols.first().map_or(0, Column::len);
    for (k, c) in cols.iter().enumerate() {
        if c.len() != n {
            return Err(Error::invalid(
                "columns",
                format!("column {k} of length {}", c.len()),
                format!("every column must have the length of the first ({n})"),
            ));
        }
    }
    if cols.is_empty() {
        return Ok(Vec::new());
    }
    let per = (BLOCK_BYTES / (cols.len() * MAX_VALUE)).max(1);
    // on the process-wide pool, which (unlike rayon's global one) also runs in a
    // forked child
    let blocks = crate::pool::shared().install(|| {
        (0..n.div_ceil(per))
            .into_par_iter()
            .map(|b| {
                let rows = b * per..((b + 1) * per).min(n);
                let rows_len = rows.len();
                let mut out = Vec::with_capacity(rows.len() * cols.len() * MAX_VALUE);
                let (mut ib, mut fb) = (itoa::Buffer::new(), zmij::Buffer::new());
                for i in rows {
                    for (k, c) in cols.iter().enumerate() {
                        if k > 0 {
                            out.push(b' ');
                        }
                        match c {
                            Column::Int(v) => out.extend_from_slice(ib.format(v[i]).as_bytes()),
                            Column::Float(v) => {
                                let x = v[i];
                                let s = if x.is_finite() {
                                    fb.format_finite(x)
                                } else if x.is_nan() {
                                    "nan"
                                } else if x > 0.0 {
                                    "inf"
                                } else {
                                    "-inf"
                                };
                                out.extend_from_slice(s.as_bytes());
                            }
                        }
                    }
                    out.push(b'\n');
                }
                debug_assert!(out.len() <= rows_len * cols.len() * MAX_VALUE);
                out
            })
            .collect()
    });
    Ok(blocks)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_read_back_exactly_and_rows_keep_their_order() {
        let xs: Vec<f64> = (0..20_000)
            .map(|k| (k as f64 * 0.7311).sin() * 10f64.powi(k % 40 - 20))
            .chain([
                0.0,
                -0.0,
                1e-5,
                1e16,
                f64::MIN_POSITIVE,
                f64::MAX,
                0.1 + 0.2,
            ])
            .collect();
        let ids: Vec<i64> = (0..xs.len() as i64).map(|k| k * 7 - 3).collect();
        let text = format_rows(&[Column::Int(&ids), Column::Float(&xs)])
            .unwrap()
            .concat();
        let text = String::from_utf8(text).unwrap();
        let mut n = 0;
        for (k, line) in text.lines().enumerate() {
            let mut it = line.split(' ');
            assert_eq!(it.next().unwrap().parse::<i64>().unwrap(), ids[k]);
            let x: f64 = it.next().unwrap().parse().unwrap();
            assert_eq!(x.to_bits(), xs[k].to_bits(), "row {k}: {line}");
            assert!(it.next().is_none());
            n += 1;
        }
        assert_eq!(n, xs.len());
        assert!(text.ends_with('\n'));
    }

    #[test]
    fn non_finite_values_are_written_as_python_does() {
        let v = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
        let text = format_rows(&[Column::Float(&v)]).unwrap().concat();
        assert_eq!(text, b"nan\ninf\n-inf\n");
    }

    #[test]
    fn columns_of_different_lengths_are_refused() {
        let e = format_rows(&[Column::Int(&[1, 2]), Column::Float(&[1.0])]).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("columns") && msg.contains("length"), "{msg}");
    }
}
