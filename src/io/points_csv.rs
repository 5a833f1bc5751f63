//! Points as CSV text, one point a line: what `omniwarp cam2world` reads (`row,col`) and
//! `world2cam` reads (`X,Y,Z`). A first line that is not numeric is a header; a UTF-8 byte
//! order mark may open it. Errors name the source and the line (`<stdin>:3: ...`).

use std::io::{BufRead, Write};
use std::path::PathBuf;

use glam::{DVec2, DVec3};

use crate::error::{Error, Result};

/// Parses one CSV line of `N` finite numbers; `None` if any field is not a number (a header).
fn fields<const N: usize>(line: &str) -> Option<std::result::Result<[f64; N], String>> {
    let parts: Vec<&str> = line.split(',').map(str::trim).collect();
    let mut out = [0.0; N];
    let mut numbers = 0;
    for (i, p) in parts.iter().enumerate() {
        let v: f64 = p.parse().ok()?;
        if !v.is_finite() {
            return Some(Err(format!("{p:?} is not a finite number")));
        }
        if i < N {
            out[i] = v;
        }
        numbers += 1;
    }
    if numbers != N {
        return Some(Err(format!(
            "expected {N} comma-separated numbers, found {numbers}"
        )));
    }
    Some(Ok(out))
}

/// Reads every line of `input` as `N` numbers (`columns` names them in errors, as
/// `row,col`); a first non-numeric line is a header. `source` names the input in errors
/// (`<stdin>`): [`Error::BadFile`] with the path `SOURCE:LINE`, or [`Error::Io`] for a
/// line that cannot be read.
///
/// ```
/// let text = "row,col\n1,2\n 3.5 , 4\n";
/// let points = omniwarp::io::points_csv::read::<2>(text.as_bytes(), "<stdin>", "row,col")?;
/// assert_eq!(points, vec![[1.0, 2.0], [3.5, 4.0]]);
/// let err = omniwarp::io::points_csv::read::<2>("1,2,3\n".as_bytes(), "<stdin>", "row,col");
/// assert_eq!(
///     err.unwrap_err().to_string(),
///     "<stdin>:1: expected 2 comma-separated numbers, found 3 (row,col)"
/// );
/// # Ok::<(), omniwarp::Error>(())
/// ```
pub fn read<const N: usize>(
    input: impl BufRead,
    source: &str,
    columns: &str,
) -> Result<Vec<[f64; N]>> {
    let at = |line_no: usize| PathBuf::from(format!("{source}:{line_no}"));
    let mut points = vec![];
    for (i, line) in input.lines().enumerate() {
        let line_no = i + 1;
        let line = line.map_err(|error| Error::Io {
            path: PathBuf::from(format!("{source}:{line_no}: cannot read")),
            error,
        })?;
        // A UTF-8 byte order mark may open the first line.
        let text = line.trim_start_matches('\u{feff}').trim();
        let msg = match fields::<N>(text) {
            Some(Ok(v)) => {
                points.push(v);
                continue;
            }
            None if line_no == 1 => continue, // a header
            Some(Err(msg)) => format!("{msg} ({columns})"),
            None => format!("expected {columns}, found {text:?}"),
        };
        return Err(Error::BadFile {
            path: at(line_no),
            msg,
        });
    }
    Ok(points)
}

/// Formats an f64 in its shortest round-trip form (`nan` for NaN), as the points commands
/// write their numbers.
///
/// ```
/// use omniwarp::io::points_csv::number;
/// assert_eq!((number(0.1), number(2.0), number(f64::NAN)), ("0.1".into(), "2.0".into(), "nan".into()));
/// ```
pub fn number(v: f64) -> String {
    if v.is_nan() {
        "nan".into()
    } else {
        format!("{v:?}")
    }
}

/// Writes one line per point: `a,b` (`nan,nan` where the point is `None`), numbers as
/// [`number`] formats them; what `omniwarp world2cam` prints.
pub fn write_pairs(out: &mut impl Write, points: &[Option<DVec2>]) -> std::io::Result<()> {
    for p in points {
        match p {
            Some(p) => writeln!(out, "{},{}", number(p.x), number(p.y))?,
            None => writeln!(out, "nan,nan")?,
        }
    }
    Ok(())
}

/// Writes one line per point: `x,y,z` (`nan,nan,nan` where the point is `None`), numbers as
/// [`number`] formats them; what `omniwarp cam2world` prints.
pub fn write_triples(out: &mut impl Write, points: &[Option<DVec3>]) -> std::io::Result<()> {
    for p in points {
        match p {
            Some(p) => writeln!(out, "{},{},{}", number(p.x), number(p.y), number(p.z))?,
            None => writeln!(out, "nan,nan,nan")?,
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_are_written_one_a_line() {
        let mut out = vec![];
        write_pairs(&mut out, &[Some(DVec2::new(0.1, -2.0)), None]).unwrap();
        assert_eq!(String::from_utf8(out).unwrap(), "0.1,-2.0\nnan,nan\n");
        let mut out = vec![];
        write_triples(&mut out, &[None, Some(DVec3::new(1.0, 1e-20, f64::NAN))]).unwrap();
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "nan,nan,nan\n1.0,1e-20,nan\n"
        );
    }

    fn msg(text: &str) -> String {
        read::<3>(text.as_bytes(), "<stdin>", "X,Y,Z")
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn headers_bom_and_bad_lines() {
        let ok = read::<3>(
            "\u{feff}X,Y,Z\n1,2,3\n-1e3, 0 ,5\n".as_bytes(),
            "s",
            "X,Y,Z",
        )
        .unwrap();
        assert_eq!(ok, vec![[1.0, 2.0, 3.0], [-1000.0, 0.0, 5.0]]);
        assert_eq!(
            read::<2>("\u{feff}1,2\n".as_bytes(), "s", "row,col").unwrap(),
            vec![[1.0, 2.0]]
        );
        assert_eq!(
            msg("1,2,3\nx,y,z\n"),
            "<stdin>:2: expected X,Y,Z, found \"x,y,z\""
        );
        assert_eq!(
            msg("1,inf,3\n"),
            "<stdin>:1: \"inf\" is not a finite number (X,Y,Z)"
        );
        assert_eq!(
            msg("h\n1,2\n"),
            "<stdin>:2: expected 3 comma-separated numbers, found 2 (X,Y,Z)"
        );
        let bad = [b'1', b',', 0xff, b'\n'];
        let e = read::<2>(&bad[..], "<stdin>", "row,col").unwrap_err();
        assert_eq!(e.to_string(), "<stdin>:1: cannot read");
        assert!(std::error::Error::source(&e).is_some());
    }
}
