//! Tables (a run's log, a sweep's runs) as Python sees them: one column per signal of the
//! schema, with its name, unit and description, its values packed as little-endian `f64` or
//! `i64` in a `bytearray` (the Python layer views them as NumPy arrays without another copy) or,
//! for text, a list of `str`.

use crane_control::signals::Signal;
use crane_runtime::output::{Field, Table};
use pyo3::prelude::*;
use pyo3::types::{PyByteArray, PyList};

/// One column: `(name, unit, description, kind, data)`, `kind` one of `f8`, `i8`, `str`.
pub type Column = (String, String, String, &'static str, Py<PyAny>);

enum Data {
    Real(Vec<u8>),
    Int(Vec<u8>),
    Text(Vec<String>),
}

/// Every column of `table`.
pub fn columns(py: Python<'_>, table: &dyn Table) -> PyResult<Vec<Column>> {
    let cols: Vec<Signal> = table.columns().to_vec();
    let n = table.rows();
    let mut data: Vec<Option<Data>> = (0..cols.len()).map(|_| None).collect();
    for i in 0..n {
        let mut j = 0;
        table.row(i, &mut |f| {
            let d = data[j].get_or_insert_with(|| match f {
                Field::Real(_) => Data::Real(Vec::with_capacity(8 * n)),
                Field::Int(_) => Data::Int(Vec::with_capacity(8 * n)),
                Field::Text(_) => Data::Text(Vec::with_capacity(n)),
            });
            match (d, f) {
                (Data::Real(v), Field::Real(x)) => v.extend_from_slice(&x.to_le_bytes()),
                (Data::Real(v), Field::Int(x)) => v.extend_from_slice(&(x as f64).to_le_bytes()),
                (Data::Int(v), Field::Int(x)) => v.extend_from_slice(&x.to_le_bytes()),
                (Data::Int(v), Field::Real(x)) => v.extend_from_slice(&(x as i64).to_le_bytes()),
                (Data::Text(v), Field::Text(s)) => v.push(s.to_string()),
                (Data::Text(v), Field::Real(x)) => v.push(crane_runtime::output::csv::real(x)),
                (Data::Text(v), Field::Int(x)) => v.push(x.to_string()),
                (Data::Real(v), Field::Text(_)) => v.extend_from_slice(&f64::NAN.to_le_bytes()),
                (Data::Int(v), Field::Text(_)) => v.extend_from_slice(&0i64.to_le_bytes()),
            }
            j += 1;
        });
    }
    let mut out = Vec::with_capacity(cols.len());
    for (c, d) in cols.iter().zip(data) {
        let (kind, obj): (&'static str, Py<PyAny>) = match d.unwrap_or(Data::Real(Vec::new())) {
            Data::Real(v) => ("f8", PyByteArray::new(py, &v).into_any().unbind()),
            Data::Int(v) => ("i8", PyByteArray::new(py, &v).into_any().unbind()),
            Data::Text(v) => ("str", PyList::new(py, v)?.into_any().unbind()),
        };
        out.push((c.name.to_string(), c.unit.to_string(), c.doc.to_string(), kind, obj));
    }
    Ok(out)
}

/// A run's events as `(t, kind, detail)`.
pub fn events(events: &[crane_runtime::events::Event]) -> Vec<(f64, &'static str, String)> {
    events.iter().map(|e| (e.t, e.kind.name(), e.kind.to_string())).collect()
}
