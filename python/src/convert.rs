//! Python values in and out: numbers checked for shape, dtype and finiteness with a message that
//! names the argument; numpy arrays out, always fresh.

use numpy::{PyArray1, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

/// Reads `obj` (a numpy array of any real dtype, or a sequence of numbers) as `n` finite
/// float32 values laid out as `shape` (row-major); `what` names it in errors.
pub fn numbers(obj: &Bound<'_, PyAny>, shape: &[usize], what: &str) -> PyResult<Vec<f32>> {
    let n: usize = shape.iter().product();
    let shape_text = format_shape(shape);
    let values: Vec<f32> = if let Ok(a) = obj.cast::<PyUntypedArray>() {
        let got = a.shape().to_vec();
        if got != shape {
            return Err(PyValueError::new_err(format!(
                "{what}: expected an array of shape {shape_text}, got shape {}",
                format_shape(&got)
            )));
        }
        let kind = a.dtype().kind();
        if !matches!(kind, b'f' | b'i' | b'u') {
            return Err(PyTypeError::new_err(format!(
                "{what}: expected real numbers, got an array of dtype {}",
                a.dtype()
            )));
        }
        let flat = a.call_method1("astype", ("float32",))?.call_method0("ravel")?;
        let flat = flat.cast::<PyArray1<f32>>()?;
        flat.readonly().as_slice()?.to_vec()
    } else {
        let v: Vec<f64> = flatten(obj, shape.len(), what)?;
        if v.len() != n {
            return Err(PyValueError::new_err(format!(
                "{what}: expected {n} numbers (shape {shape_text}), got {}",
                v.len()
            )));
        }
        v.into_iter().map(|x| x as f32).collect()
    };
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{what}: element {i} is {}, every element must be a finite number",
            values[i]
        )));
    }
    Ok(values)
}

/// A fixed-size vector of `N` finite numbers.
pub fn vector<const N: usize>(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<[f32; N]> {
    let v = numbers(obj, &[N], what)?;
    Ok(std::array::from_fn(|i| v[i]))
}

fn flatten(obj: &Bound<'_, PyAny>, depth: usize, what: &str) -> PyResult<Vec<f64>> {
    if depth == 0 {
        if obj.is_instance_of::<pyo3::types::PyBool>() {
            return Err(PyTypeError::new_err(format!("{what}: expected numbers, got a bool")));
        }
        return obj
            .extract::<f64>()
            .map(|v| vec![v])
            .map_err(|_| PyTypeError::new_err(format!("{what}: expected numbers, got {}", type_name(obj))));
    }
    let seq = obj.try_iter().map_err(|_| {
        PyTypeError::new_err(format!(
            "{what}: expected a sequence of numbers, got {}",
            type_name(obj)
        ))
    })?;
    let mut out = Vec::new();
    for item in seq {
        out.extend(flatten(&item?, depth - 1, what)?);
    }
    Ok(out)
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "an unknown type".into())
}

fn format_shape(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")
        ),
    }
}

/// A fresh float32 array of `shape` from `data` (row-major).
pub fn array_f32<'py>(py: Python<'py>, data: Vec<f32>, shape: &[usize]) -> PyResult<Bound<'py, PyAny>> {
    let a = PyArray1::from_vec(py, data);
    if shape.len() == 1 {
        Ok(a.into_any())
    } else {
        Ok(a.reshape(shape.to_vec())?.into_any())
    }
}

/// A fresh uint8 array of `shape` from `data` (row-major).
pub fn array_u8<'py>(py: Python<'py>, data: Vec<u8>, shape: &[usize]) -> PyResult<Bound<'py, PyAny>> {
    let a = PyArray1::from_vec(py, data);
    Ok(a.reshape(shape.to_vec())?.into_any())
}

/// A fresh bool array from `data`.
pub fn array_bool<'py>(py: Python<'py>, data: Vec<bool>) -> Bound<'py, PyAny> {
    PyArray1::from_vec(py, data).into_any()
}
