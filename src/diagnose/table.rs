//! The residual table: one row per compared sample, for people who analyse elsewhere
//! (pandas, polars, MATLAB; issue 9 part 6). `sysid compare --residuals FILE` writes it.
//!
//! Columns, in this order (units in the names; SI is converted to the log's units here):
//!
//! | column | meaning |
//! | --- | --- |
//! | `file` | the log the sample came from |
//! | `line` | its 1-based line in that file (empty where not known) |
//! | `t_s` | time within the file, s |
//! | `regime` | the model's regime there (pump stage, valve state, ...) |
//! | `d_mm` | pump or actuator length d, mm |
//! | `v_mm_s` | `v = dd/dt`, mm/s, as `effects.toml` writes it (the pump's own `-dd/dt` sign flipped) |
//! | `sgn_v` | `sgn(v)`: +1 lengthening, -1 shortening, 0 at rest |
//! | `force_measured_n`, `force_modelled_n` | force in the kind's convention (pump compressive +, actuator pushing +), N |
//! | `force_residual_n` | measured - modelled force, N |
//! | `pressure_measured_kpa`, `pressure_modelled_kpa` | tank pressure, kPa gauge |
//! | `pressure_residual_kpa` | measured - modelled tank pressure, kPa |
//! | `t_since_edge_s` | time since the valve edge, s (transient) |
//! | `p_tank0_kpa` | the log's initial tank pressure, kPa gauge (actuator, transient) |
//! | `force_model_rate_n_s` | the model force's rate of change, N/s (transient) |
//!
//! then any named columns appended with [`ResidualTable::append`] (the residual
//! signature's terms). A value that a kind does not have (pressure in a transient log
//! without a tank-pressure model, `d` and `v` of a valve step held still) is NaN here,
//! an empty field in CSV and a null in Parquet; every table has the columns above, so
//! a script reads every kind alike.
//!
//! The table is derived output: writing it replaces an existing file, whole (through a
//! temporary file and a rename), never half of one.

use super::evidence::var;
use super::subject::Evaluation;
use crate::dataset::Kind;
use crate::{Error, Result};
use std::path::Path;

/// A named column of numbers, NaN where a sample has no value.
#[derive(Debug, Clone, PartialEq)]
pub struct NumberColumn {
    /// the column's name, its unit last (`force_residual_n`)
    pub name: String,
    /// one value per row
    pub values: Vec<f64>,
}

/// One row per sample of an [`Evaluation`]: where it came from and the numbers there.
#[derive(Debug, Clone, PartialEq)]
pub struct ResidualTable {
    /// the file of each row
    pub file: Vec<String>,
    /// the 1-based file line of each row (0 where not known)
    pub line: Vec<usize>,
    /// the regime of each row
    pub regime: Vec<String>,
    /// `t_s` and the numbers after it, in column order
    pub numbers: Vec<NumberColumn>,
}

/// Which format a table is written in, from the path's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TableFormat {
    /// comma-separated, a header line of column names
    Csv,
    /// Apache Parquet (only when built with `--features polars`)
    Parquet,
}

impl TableFormat {
    /// The format `path` asks for: `.csv` or `.parquet`. A `.parquet` path is refused
    /// when this build has no Parquet writer.
    pub fn of(path: &Path) -> Result<TableFormat> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("csv") => Ok(TableFormat::Csv),
            Some("parquet") if cfg!(feature = "polars") => Ok(TableFormat::Parquet),
            Some("parquet") => Err(Error::File {
                path: path.into(),
                message: "this sysid writes no Parquet: rebuild it with `cargo build --release \
                          --features polars`, or write a .csv table"
                    .into(),
            }),
            _ => Err(Error::File {
                path: path.into(),
                message: "a residual table is written as .csv or .parquet: name the file so".into(),
            }),
        }
    }
}

/// The variables of an [`Evaluation`] the table carries besides `d`, `v` and the
/// pressure, already in the column's unit: the variable's name and the column's.
const CARRIED: [(&str, &str); 3] = [
    (var::SINCE_EDGE, "t_since_edge_s"),
    (var::P0_LOG, "p_tank0_kpa"),
    (var::DFDT, "force_model_rate_n_s"),
];

impl ResidualTable {
    /// The table of `e`, a `kind` model evaluated on its data. The modelled pressure is
    /// the measured one less the residual (`P_model = P_measured - r_P`).
    pub fn new(kind: Kind, e: &Evaluation) -> ResidualTable {
        let n = e.force_residual.len();
        let variable = |name: &str| {
            e.variable(name)
                .filter(|v| v.len() == n)
                .map(<[f64]>::to_vec)
        };
        // The pump's speed is its compression speed, -dd/dt; the actuator's is dd/dt.
        // (`+ 0.0` writes a sample at rest as 0, not -0.)
        let sign = match kind {
            Kind::Pump => -1.0,
            Kind::Actuator | Kind::Transient => 1.0,
        };
        let flip = |s: Vec<f64>| -> Vec<f64> { s.iter().map(|x| sign * x + 0.0).collect() };
        let v = variable(var::SPEED).map(flip);
        let sgn_v = variable(var::DIRECTION).map(flip);
        let p_measured = variable(var::PRESSURE).filter(|_| e.pressure_residual.len() == n);
        let p_model = p_measured.as_ref().map(|p| {
            p.iter()
                .zip(&e.pressure_residual)
                .map(|(p, r)| p - r)
                .collect()
        });
        let p_residual = p_measured.as_ref().map(|_| e.pressure_residual.clone());
        let mut numbers = vec![
            ("t_s", Some(e.time.clone())),
            ("d_mm", variable(var::D)),
            ("v_mm_s", v),
            ("sgn_v", sgn_v),
            ("force_measured_n", Some(e.force.clone())),
            ("force_modelled_n", Some(e.force_model.clone())),
            ("force_residual_n", Some(e.force_residual.clone())),
            ("pressure_measured_kpa", p_measured),
            ("pressure_modelled_kpa", p_model),
            ("pressure_residual_kpa", p_residual),
        ];
        numbers.extend(CARRIED.iter().map(|&(v, c)| (c, variable(v))));
        ResidualTable {
            file: e
                .file
                .iter()
                .map(|&f| e.files.get(f).cloned().unwrap_or_default())
                .collect(),
            line: (0..n)
                .map(|i| e.line.get(i).copied().unwrap_or(0))
                .collect(),
            regime: (0..n)
                .map(|i| {
                    let r = e
                        .regime
                        .get(i)
                        .and_then(|&r| e.regime_names.get(r as usize));
                    r.cloned().unwrap_or_default()
                })
                .collect(),
            numbers: numbers
                .into_iter()
                .map(|(name, values)| NumberColumn {
                    name: name.to_string(),
                    values: values
                        .filter(|v| v.len() == n)
                        .unwrap_or_else(|| vec![f64::NAN; n]),
                })
                .collect(),
        }
    }

    /// Rows (samples).
    pub fn rows(&self) -> usize {
        self.file.len()
    }

    /// The column names, in order.
    pub fn names(&self) -> Vec<&str> {
        let mut names = vec!["file", "line"];
        names.push(&self.numbers[0].name);
        names.push("regime");
        names.extend(self.numbers[1..].iter().map(|c| c.name.as_str()));
        names
    }

    /// A numeric column by name.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.numbers
            .iter()
            .find(|c| c.name == name)
            .map(|c| c.values.as_slice())
    }

    /// Append a named column (a signature term's values, one per row, NaN where none).
    /// Refused when its length is not the table's or its name is taken.
    pub fn append(&mut self, name: &str, values: Vec<f64>) -> Result<()> {
        if values.len() != self.rows() {
            return Err(Error::Data(format!(
                "column `{name}` has {} values for a table of {} rows",
                values.len(),
                self.rows()
            )));
        }
        if self.names().contains(&name) {
            return Err(Error::Data(format!(
                "the residual table already has a column `{name}`"
            )));
        }
        self.numbers.push(NumberColumn {
            name: name.to_string(),
            values,
        });
        Ok(())
    }

    /// The table as CSV: a header of column names, then one line per row. Numbers are
    /// written in the shortest form that reads back to the same f64; NaN is an empty field.
    pub fn to_csv(&self) -> Vec<u8> {
        let mut w = csv::Writer::from_writer(Vec::new());
        let number = |x: f64| {
            if x.is_nan() {
                String::new()
            } else {
                x.to_string()
            }
        };
        // Writing to memory cannot fail but for a row of the wrong width, which the
        // table's own shape rules out.
        let row = |w: &mut csv::Writer<Vec<u8>>, fields: Vec<String>| {
            w.write_record(&fields)
                .expect("a table row is written to memory");
        };
        row(&mut w, self.names().iter().map(|s| s.to_string()).collect());
        for i in 0..self.rows() {
            let mut fields = vec![
                self.file[i].clone(),
                match self.line[i] {
                    0 => String::new(),
                    l => l.to_string(),
                },
                number(self.numbers[0].values[i]),
                self.regime[i].clone(),
            ];
            fields.extend(self.numbers[1..].iter().map(|c| number(c.values[i])));
            row(&mut w, fields);
        }
        w.into_inner().expect("an in-memory CSV flushes")
    }

    /// Write the table to `path` in the format its extension names ([`TableFormat::of`]),
    /// whole or not at all, replacing a file already there.
    pub fn write(&self, path: &Path) -> Result<()> {
        let bytes = match TableFormat::of(path)? {
            TableFormat::Csv => self.to_csv(),
            TableFormat::Parquet => self.to_parquet(path)?,
        };
        crate::files::write_atomic(path, &bytes)
    }

    #[cfg(feature = "polars")]
    fn to_parquet(&self, path: &Path) -> Result<Vec<u8>> {
        super::parquet::to_parquet(self).map_err(|e| Error::File {
            path: path.into(),
            message: format!("the Parquet writer failed: {e}"),
        })
    }

    #[cfg(not(feature = "polars"))]
    fn to_parquet(&self, path: &Path) -> Result<Vec<u8>> {
        // `TableFormat::of` refuses Parquet first; this says so again if called anyway.
        Err(Error::File {
            path: path.into(),
            message: "this sysid writes no Parquet: rebuild it with `--features polars`".into(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::subject::Variable;

    fn evaluation() -> Evaluation {
        let mut e = Evaluation {
            force: vec![1.0, 2.0, 3.0],
            force_model: vec![0.5, 2.5, 3.0],
            force_residual: vec![0.5, -0.5, 0.0],
            pressure_residual: vec![0.1, 0.2, 0.3],
            time: vec![0.0, 0.01, 0.02],
            file: vec![0, 0, 1],
            line: vec![7, 8, 0],
            files: vec!["a, b.csv".into(), "c.csv".into()],
            variables: vec![
                Variable::new(var::SPEED, vec![10.0, 0.0, -10.0]),
                Variable::new(var::DIRECTION, vec![1.0, 0.0, -1.0]),
                Variable::new(var::PRESSURE, vec![100.0, 101.0, 102.0]),
            ],
            ..Default::default()
        };
        for r in ["stage 1", "stage 1", "rest"] {
            e.push_regime(r);
        }
        e
    }

    #[test]
    fn pump_columns_are_in_the_physics_convention() {
        let t = ResidualTable::new(Kind::Pump, &evaluation());
        assert_eq!(t.rows(), 3);
        assert_eq!(t.column("v_mm_s").unwrap(), &[-10.0, 0.0, 10.0]);
        assert_eq!(t.column("sgn_v").unwrap(), &[-1.0, 0.0, 1.0]);
        assert!(t.column("sgn_v").unwrap()[1].is_sign_positive());
        let pm = t.column("pressure_modelled_kpa").unwrap();
        assert!((pm[2] - 101.7).abs() < 1e-12);
        assert!(t.column("d_mm").unwrap().iter().all(|x| x.is_nan()));
        assert_eq!(t.regime, vec!["stage 1", "stage 1", "rest"]);
    }

    #[test]
    fn csv_quotes_names_and_leaves_missing_values_empty() {
        let mut t = ResidualTable::new(Kind::Actuator, &evaluation());
        t.append("1", vec![1.0; 3]).unwrap();
        assert!(t.append("1", vec![1.0; 3]).is_err());
        assert!(t.append("x", vec![1.0; 2]).is_err());
        let text = String::from_utf8(t.to_csv()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 4);
        assert!(lines[0].starts_with("file,line,t_s,regime,d_mm,v_mm_s,sgn_v,force_measured_n"));
        assert!(lines[0].ends_with(",1"));
        assert!(lines[1].starts_with("\"a, b.csv\",7,0,stage 1,,10,1,1,0.5,0.5,100,"));
        assert!(lines[3].starts_with("c.csv,,0.02,rest,"));
    }

    #[test]
    fn formats_follow_the_extension() {
        assert_eq!(
            TableFormat::of(Path::new("r.CSV")).unwrap(),
            TableFormat::Csv
        );
        assert!(TableFormat::of(Path::new("r.txt")).is_err());
        assert_eq!(
            TableFormat::of(Path::new("r.parquet")).is_ok(),
            cfg!(feature = "polars")
        );
    }
}
