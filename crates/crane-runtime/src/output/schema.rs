//! A [`Table`]'s schema beside its CSV file, after the Frictionless table schema: one field per
//! column, in order, with `name`, `type` (`number`, `integer`, `string`, from the first row),
//! `unit` and `description`.

use serde_json::json;

use super::{Field, Table};

/// The schema of `table`, written beside it as `path` (`log.csv`, `runs.csv`).
pub fn render(table: &dyn Table, path: &str) -> Result<Vec<u8>, String> {
    let mut types = Vec::with_capacity(table.columns().len());
    if table.rows() > 0 {
        table.row(0, &mut |v| {
            types.push(match v {
                Field::Int(_) => "integer",
                Field::Text(_) => "string",
                Field::Real(_) => "number",
            })
        });
    }
    let fields: Vec<serde_json::Value> = table
        .columns()
        .iter()
        .enumerate()
        .map(|(j, c)| {
            let ty = types.get(j).copied().unwrap_or("number");
            json!({ "name": c.name, "type": ty, "unit": c.unit, "description": c.doc })
        })
        .collect();
    let doc = json!({
        "path": path,
        "format": "csv",
        "rows": table.rows(),
        "schema": { "fields": fields, "missingValues": ["NaN"] },
    });
    serde_json::to_vec_pretty(&doc).map_err(|e| e.to_string())
}
