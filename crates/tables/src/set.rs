//! [`TableSet`]: several dependent variables sharing one grid, as loaded
//! from one file.

use crate::axis::Axis;
use crate::error::{ParseFault, TableError};
use crate::multi::MultiTable;
use crate::options::TableOptions;
use crate::table::Table;
use std::path::Path;

/// Dependent variables sharing one grid, with the file's comment lines
/// (provenance, units). Values are row-major, last axis fastest.
#[derive(Debug, Clone, PartialEq)]
pub struct TableSet {
    pub(crate) source: String,
    pub(crate) axes: Vec<Axis>,
    pub(crate) vars: Vec<(String, Vec<f64>)>,
    pub(crate) comments: Vec<String>,
}

impl TableSet {
    /// Load a `.csv` (long form) or `.toml` table file, validating everything.
    pub fn load(path: &Path) -> Result<TableSet, TableError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| TableError::Io {
            path: name.clone(),
            message: e.to_string(),
        })?;
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
        {
            Some(e) if e == "csv" => TableSet::from_csv_str(&text, &name),
            Some(e) if e == "toml" => TableSet::from_toml_str(&text, &name),
            _ => Err(TableError::Parse {
                source_name: name,
                line: None,
                column: None,
                fault: ParseFault::UnknownFormat,
            }),
        }
    }

    /// Parse the CSV long form (see the crate README). `source_name` names
    /// the text in error messages.
    pub fn from_csv_str(text: &str, source_name: &str) -> Result<TableSet, TableError> {
        crate::csv::parse(text, source_name)
    }

    /// Parse the TOML form (see the crate README).
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<TableSet, TableError> {
        crate::toml_form::parse(text, source_name)
    }

    /// Build a set directly from axes and named row-major value arrays.
    pub fn from_parts(
        source_name: &str,
        axes: Vec<Axis>,
        vars: Vec<(String, Vec<f64>)>,
    ) -> TableSet {
        TableSet {
            source: source_name.to_string(),
            axes,
            vars,
            comments: Vec::new(),
        }
    }

    /// The file name the set came from.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The shared axes, in table order.
    pub fn axes(&self) -> &[Axis] {
        &self.axes
    }

    /// Axis names in table order.
    pub fn axis_names(&self) -> Vec<&str> {
        self.axes.iter().map(Axis::name).collect()
    }

    /// Dependent-variable names, in file order.
    pub fn vars(&self) -> Vec<&str> {
        self.vars.iter().map(|(n, _)| n.as_str()).collect()
    }

    /// Row-major values of variable `var`.
    pub fn values(&self, var: &str) -> Option<&[f64]> {
        self.vars
            .iter()
            .find(|(n, _)| n == var)
            .map(|(_, v)| v.as_slice())
    }

    /// The comment lines of the file, without the leading `#`.
    pub fn comments(&self) -> &[String] {
        &self.comments
    }

    /// Build the [`MultiTable`] of variables `vars` (in that order) with
    /// `opts`, named `vars` joined by `+` (e.g. `cl+cd+cm`).
    pub fn multi(&self, vars: &[&str], opts: TableOptions) -> Result<MultiTable, TableError> {
        let mut tables = Vec::with_capacity(vars.len());
        for v in vars {
            tables.push(self.table(v, opts)?);
        }
        MultiTable::from_tables(&vars.join("+"), &tables)
    }

    /// Build the [`Table`] of variable `var` with `opts`.
    pub fn table(&self, var: &str, opts: TableOptions) -> Result<Table, TableError> {
        let values = self
            .values(var)
            .ok_or_else(|| TableError::UnknownVariable {
                source_name: self.source.clone(),
                var: var.to_string(),
                available: self.vars().join(", "),
            })?;
        Table::new(var, self.axes.clone(), values.to_vec(), opts)
    }
}
