//! MANIAC semantic event chains (`SEC.dat`): one row per object pair over the keyframes.

use std::path::Path;

use serde::Serialize;

use crate::error::{DatasetError, Result};

/// One entry of a semantic event chain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SecRelation {
    /// `0`
    NoConnection,
    /// `1`
    Touching,
    /// `9`: one of the two segments is absent in that keyframe.
    Absent,
}

/// The relations of one pair of segments over time.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct SecRow {
    pub segment_a: String,
    pub segment_b: String,
    pub relations: Vec<SecRelation>,
}

/// A semantic event chain: all rows have the same number of columns.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Sec {
    pub rows: Vec<SecRow>,
}

impl Sec {
    /// Number of time columns (keyframes of the chain).
    pub fn columns(&self) -> usize {
        self.rows.first().map_or(0, |r| r.relations.len())
    }
}

/// Parses `SEC.dat` text; `path` is only used in error messages.
pub fn parse_sec(path: &Path, text: &str) -> Result<Sec> {
    let error = |line: usize, message: String| DatasetError::Line {
        path: path.to_owned(),
        line,
        message,
    };
    let mut rows: Vec<SecRow> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let mut fields = raw.split_whitespace();
        let Some(segment_a) = fields.next() else {
            continue;
        };
        let segment_b = fields
            .next()
            .ok_or_else(|| error(line, "expected two segment ids and the relations".into()))?;
        let relations = fields
            .map(|f| match f {
                "0" => Ok(SecRelation::NoConnection),
                "1" => Ok(SecRelation::Touching),
                "9" => Ok(SecRelation::Absent),
                other => Err(error(
                    line,
                    format!("relation code {other:?} is not 0, 1 or 9"),
                )),
            })
            .collect::<Result<Vec<_>>>()?;
        if let Some(first) = rows.first()
            && first.relations.len() != relations.len()
        {
            return Err(error(
                line,
                format!(
                    "{} relation columns, the first row has {}",
                    relations.len(),
                    first.relations.len()
                ),
            ));
        }
        rows.push(SecRow {
            segment_a: segment_a.to_owned(),
            segment_b: segment_b.to_owned(),
            relations,
        });
    }
    if rows.is_empty() {
        return Err(error(0, "no rows".into()));
    }
    Ok(Sec { rows })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_rows_and_codes() {
        let sec = parse_sec(Path::new("SEC.dat"), "3\t4\t0\t1\t\n3\t5\t9\t0\t\n").expect("parse");
        assert_eq!(sec.columns(), 2);
        assert_eq!(sec.rows[1].segment_b, "5");
        assert_eq!(
            sec.rows[1].relations,
            vec![SecRelation::Absent, SecRelation::NoConnection]
        );
    }

    #[test]
    fn rejects_bad_codes_and_ragged_rows_with_line_numbers() {
        let e = parse_sec(Path::new("x/SEC.dat"), "3 4 0 1\n3 5 0 7\n").expect_err("bad code");
        assert_eq!(
            e.to_string(),
            "x/SEC.dat:2: relation code \"7\" is not 0, 1 or 9"
        );
        let e = parse_sec(Path::new("x/SEC.dat"), "3 4 0 1\n3 5 0\n").expect_err("ragged");
        assert!(e.to_string().starts_with("x/SEC.dat:2: 1 relation columns"));
        assert!(parse_sec(Path::new("x"), "\n\n").is_err());
    }
}
