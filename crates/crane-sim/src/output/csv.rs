//! `log.csv`: the header is the schema's names, each row the values of one sample. Numbers are
//! written in the shortest form that reads back to the same `f64` (`ryu`), NaN as `NaN`.

use crane_control::signals::Value;

use super::LogFormat;
use crate::observe::Log;

/// The CSV log.
pub struct Csv;

impl LogFormat for Csv {
    fn file_name(&self) -> &'static str {
        "log.csv"
    }
    fn render(&self, log: &Log) -> Result<Vec<u8>, String> {
        let e = |x: csv::Error| x.to_string();
        let mut w = csv::Writer::from_writer(Vec::with_capacity(log.rows() * log.columns().len() * 12));
        w.write_record(log.columns().iter().map(|c| c.name)).map_err(e)?;
        let mut b = ryu::Buffer::new();
        let mut ints = itoa::Buffer::new();
        for i in 0..log.rows() {
            for v in log.row(i) {
                match *v {
                    Value::Real(x) if x.is_finite() => w.write_field(b.format_finite(x)),
                    Value::Real(x) if x.is_nan() => w.write_field("NaN"),
                    Value::Real(x) => w.write_field(if x > 0.0 { "inf" } else { "-inf" }),
                    Value::Int(n) => w.write_field(ints.format(n)),
                    Value::Text(s) => w.write_field(s),
                }
                .map_err(e)?;
            }
            w.write_record(None::<&[u8]>).map_err(e)?;
        }
        w.into_inner().map_err(|x| x.to_string())
    }
}
