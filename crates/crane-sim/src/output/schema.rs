//! `log.json`: the log's schema beside `log.csv`, after the Frictionless table schema: one field
//! per column, in order, with `name`, `type` (`number`, `integer`, `string`), `unit` and
//! `description`.

use crane_control::signals::Value;
use serde_json::json;

use super::LogFormat;
use crate::observe::Log;

/// The schema file.
pub struct Schema;

impl LogFormat for Schema {
    fn file_name(&self) -> &'static str {
        "log.json"
    }
    fn render(&self, log: &Log) -> Result<Vec<u8>, String> {
        let first = (log.rows() > 0).then(|| log.row(0));
        let fields: Vec<serde_json::Value> = log
            .columns()
            .iter()
            .enumerate()
            .map(|(j, c)| {
                let ty = match first.map(|r| r[j]) {
                    Some(Value::Int(_)) => "integer",
                    Some(Value::Text(_)) => "string",
                    _ => "number",
                };
                json!({ "name": c.name, "type": ty, "unit": c.unit, "description": c.doc })
            })
            .collect();
        let doc = json!({
            "path": "log.csv",
            "format": "csv",
            "rows": log.rows(),
            "schema": { "fields": fields, "missingValues": ["NaN"] },
        });
        serde_json::to_vec_pretty(&doc).map_err(|e| e.to_string())
    }
}
