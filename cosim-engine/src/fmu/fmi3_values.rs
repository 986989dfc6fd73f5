//! FMI 3.0 values the master cannot pass through as they are: the types
//! the scalar view widens (Float32 as Real, Int8 … UInt64 as Integer,
//! Binary as hex text) and array elements, which the view names one by
//! one while the FMU reads and writes whole arrays (FMI 3.0 §2.2.6.2:
//! `nValues` counts every element of every value reference, row-major).
//!
//! A batch of the view's value references is grouped by FMI 3.0 type; per
//! type one get call fetches every array involved, and the elements asked
//! for are picked out. A set of some elements of an array first reads the
//! array (the others keep their values), then writes it whole.

use std::collections::HashMap;
use std::ffi::{c_int, c_void, CStr};

use model_description::{Element3, Type3};

use super::fmi3::Api3;

/// One value in the master's terms: Real, Integer (64 bits), Boolean, or
/// text (a String's bytes, a Binary's hex digits), without the NUL.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Val {
    F(f64),
    I(i64),
    B(bool),
    T(Vec<u8>),
}

/// A failed call: its name and status, or the master's refusal.
pub(crate) type Failed = (&'static str, c_int);

/// The status the master reports for a call it refused.
const REFUSED: c_int = 3;

/// Hex digits of bytes (lower case), as Binary values are recorded.
fn hex(bytes: &[u8]) -> Vec<u8> {
    const DIGITS: &[u8; 16] = b"0123456789abcdef";
    bytes
        .iter()
        .flat_map(|b| [DIGITS[usize::from(b >> 4)], DIGITS[usize::from(b & 15)]])
        .collect()
}

/// Bytes of hex digits (either case; an optional `0x`), `None` if malformed.
fn unhex(text: &[u8]) -> Option<Vec<u8>> {
    let t = text.strip_prefix(b"0x").unwrap_or(text);
    if !t.len().is_multiple_of(2) {
        return None;
    }
    let digit = |c: u8| (c as char).to_digit(16).map(|d| d as u8);
    t.chunks(2)
        .map(|p| Some(digit(p[0])? << 4 | digit(p[1])?))
        .collect()
}

/// `fmi3Get<T>` of `vrs` into `n` values of Rust type `$t`, each turned
/// into a [`Val`] by `$conv` (which may refuse it).
macro_rules! read_as {
    ($f:expr, $c:expr, $name:literal, $t:ty, $vrs:expr, $n:expr, $conv:expr) => {{
        let Some(f) = $f else {
            return Err((concat!($name, " (the FMU does not export it)"), REFUSED));
        };
        let mut buf: Vec<$t> = vec![<$t>::default(); $n];
        // SAFETY: a live instance; `vrs` and `buf` are the lengths passed.
        let s = unsafe { f($c, $vrs.as_ptr(), $vrs.len(), buf.as_mut_ptr(), buf.len()) };
        if !super::common::succeeded(s) {
            return Err(($name, s));
        }
        buf.into_iter()
            .map($conv)
            .collect::<Result<Vec<Val>, Failed>>()
    }};
}

/// `fmi3Set<T>` of `vrs` from values turned into `$t` by `$conv`.
macro_rules! write_as {
    ($f:expr, $c:expr, $name:literal, $t:ty, $vrs:expr, $vals:expr, $conv:expr) => {{
        let Some(f) = $f else {
            return Err((concat!($name, " (the FMU does not export it)"), REFUSED));
        };
        let buf = $vals
            .iter()
            .map($conv)
            .collect::<Option<Vec<$t>>>()
            .ok_or((
                concat!($name, " (a value outside the variable's type)"),
                REFUSED,
            ))?;
        // SAFETY: a live instance; `vrs` and `buf` are the lengths passed.
        let s = unsafe { f($c, $vrs.as_ptr(), $vrs.len(), buf.as_ptr(), buf.len()) };
        if !super::common::succeeded(s) {
            return Err(($name, s));
        }
        Ok(())
    }};
}

fn int<T: TryFrom<i64>>(v: &Val) -> Option<T> {
    match v {
        Val::I(i) => T::try_from(*i).ok(),
        _ => None,
    }
}

fn float(v: &Val) -> Option<f64> {
    match v {
        Val::F(x) => Some(*x),
        _ => None,
    }
}

impl Api3 {
    /// Read `n` values (every element of `vrs`, all of type `ty`).
    fn read(
        &mut self,
        c: *mut c_void,
        ty: Type3,
        vrs: &[u32],
        n: usize,
    ) -> Result<Vec<Val>, Failed> {
        let wide = |x: i64| Ok(Val::I(x));
        match ty {
            Type3::Float32 => {
                read_as!(
                    self.f.get_float32,
                    c,
                    "fmi3GetFloat32",
                    f32,
                    vrs,
                    n,
                    |x| Ok(Val::F(f64::from(x)))
                )
            }
            Type3::Float64 => read_as!(
                Some(self.f.get_float64),
                c,
                "fmi3GetFloat64",
                f64,
                vrs,
                n,
                |x| Ok(Val::F(x))
            ),
            Type3::Int8 => read_as!(self.f.get_int8, c, "fmi3GetInt8", i8, vrs, n, |x| wide(
                x.into()
            )),
            Type3::UInt8 => read_as!(self.f.get_uint8, c, "fmi3GetUInt8", u8, vrs, n, |x| wide(
                x.into()
            )),
            Type3::Int16 => read_as!(self.f.get_int16, c, "fmi3GetInt16", i16, vrs, n, |x| wide(
                x.into()
            )),
            Type3::UInt16 => {
                read_as!(
                    self.f.get_uint16,
                    c,
                    "fmi3GetUInt16",
                    u16,
                    vrs,
                    n,
                    |x| wide(x.into())
                )
            }
            Type3::Int32 => {
                read_as!(
                    Some(self.f.get_int32),
                    c,
                    "fmi3GetInt32",
                    i32,
                    vrs,
                    n,
                    |x| wide(x.into())
                )
            }
            Type3::UInt32 => {
                read_as!(
                    self.f.get_uint32,
                    c,
                    "fmi3GetUInt32",
                    u32,
                    vrs,
                    n,
                    |x| wide(x.into())
                )
            }
            Type3::Int64 | Type3::Enumeration => {
                read_as!(Some(self.f.get_int64), c, "fmi3GetInt64", i64, vrs, n, wide)
            }
            Type3::UInt64 => read_as!(self.f.get_uint64, c, "fmi3GetUInt64", u64, vrs, n, |x| {
                i64::try_from(x).map(Val::I).map_err(|_| {
                    (
                        "fmi3GetUInt64 (a value beyond 2^63, which the master cannot hold)",
                        REFUSED,
                    )
                })
            }),
            Type3::Boolean => {
                read_as!(
                    Some(self.f.get_boolean),
                    c,
                    "fmi3GetBoolean",
                    u8,
                    vrs,
                    n,
                    |x| Ok(Val::B(x != 0))
                )
            }
            Type3::String => {
                read_as!(
                    Some(self.f.get_string),
                    c,
                    "fmi3GetString",
                    fmi_ctypes::fmi3String,
                    vrs,
                    n,
                    |p| {
                        if p.is_null() {
                            return Err(("fmi3GetString (a NULL string)", REFUSED));
                        }
                        // SAFETY: the FMU returned a NUL-terminated string, valid
                        // until its next call; it is copied here.
                        Ok(Val::T(unsafe { CStr::from_ptr(p) }.to_bytes().to_vec()))
                    }
                )
            }
            Type3::Binary => {
                let Some(f) = self.f.get_binary else {
                    return Err(("fmi3GetBinary (the FMU does not export it)", REFUSED));
                };
                let mut sizes = vec![0usize; n];
                let mut ptrs = vec![std::ptr::null::<u8>(); n];
                // SAFETY: a live instance; `vrs`, `sizes` and `ptrs` are the
                // lengths passed.
                let s = unsafe {
                    f(
                        c,
                        vrs.as_ptr(),
                        vrs.len(),
                        sizes.as_mut_ptr(),
                        ptrs.as_mut_ptr(),
                        n,
                    )
                };
                if !super::common::succeeded(s) {
                    return Err(("fmi3GetBinary", s));
                }
                sizes
                    .iter()
                    .zip(&ptrs)
                    .map(|(&len, &p)| {
                        if p.is_null() && len > 0 {
                            return Err(("fmi3GetBinary (a NULL value)", REFUSED));
                        }
                        let bytes = if len == 0 {
                            &[][..]
                        } else {
                            // SAFETY: the FMU's `len` bytes at `p`, valid until
                            // its next call; copied here.
                            unsafe { std::slice::from_raw_parts(p, len) }
                        };
                        Ok(Val::T(hex(bytes)))
                    })
                    .collect()
            }
        }
    }

    /// Write every element of `vrs` (all of type `ty`) from `vals`.
    fn write(
        &mut self,
        c: *mut c_void,
        ty: Type3,
        vrs: &[u32],
        vals: &[Val],
    ) -> Result<(), Failed> {
        match ty {
            Type3::Float32 => {
                write_as!(
                    self.f.set_float32,
                    c,
                    "fmi3SetFloat32",
                    f32,
                    vrs,
                    vals,
                    |v| float(v).map(|x| x as f32)
                )
            }
            Type3::Float64 => write_as!(
                Some(self.f.set_float64),
                c,
                "fmi3SetFloat64",
                f64,
                vrs,
                vals,
                float
            ),
            Type3::Int8 => write_as!(self.f.set_int8, c, "fmi3SetInt8", i8, vrs, vals, int::<i8>),
            Type3::UInt8 => write_as!(
                self.f.set_uint8,
                c,
                "fmi3SetUInt8",
                u8,
                vrs,
                vals,
                int::<u8>
            ),
            Type3::Int16 => write_as!(
                self.f.set_int16,
                c,
                "fmi3SetInt16",
                i16,
                vrs,
                vals,
                int::<i16>
            ),
            Type3::UInt16 => write_as!(
                self.f.set_uint16,
                c,
                "fmi3SetUInt16",
                u16,
                vrs,
                vals,
                int::<u16>
            ),
            Type3::Int32 => write_as!(
                Some(self.f.set_int32),
                c,
                "fmi3SetInt32",
                i32,
                vrs,
                vals,
                int::<i32>
            ),
            Type3::UInt32 => write_as!(
                self.f.set_uint32,
                c,
                "fmi3SetUInt32",
                u32,
                vrs,
                vals,
                int::<u32>
            ),
            Type3::Int64 | Type3::Enumeration => {
                write_as!(
                    Some(self.f.set_int64),
                    c,
                    "fmi3SetInt64",
                    i64,
                    vrs,
                    vals,
                    int::<i64>
                )
            }
            Type3::UInt64 => write_as!(
                self.f.set_uint64,
                c,
                "fmi3SetUInt64",
                u64,
                vrs,
                vals,
                int::<u64>
            ),
            Type3::Boolean => write_as!(
                Some(self.f.set_boolean),
                c,
                "fmi3SetBoolean",
                u8,
                vrs,
                vals,
                |v| match v {
                    Val::B(b) => Some(u8::from(*b)),
                    _ => None,
                }
            ),
            Type3::String => {
                let texts = vals
                    .iter()
                    .map(|v| match v {
                        Val::T(t) => std::ffi::CString::new(t.clone()).ok(),
                        _ => None,
                    })
                    .collect::<Option<Vec<_>>>()
                    .ok_or(("fmi3SetString (a text with a NUL character)", REFUSED))?;
                let ptrs: Vec<fmi_ctypes::fmi3String> = texts.iter().map(|t| t.as_ptr()).collect();
                write_as!(
                    Some(self.f.set_string),
                    c,
                    "fmi3SetString",
                    fmi_ctypes::fmi3String,
                    vrs,
                    ptrs,
                    |p: &fmi_ctypes::fmi3String| Some(*p)
                )
            }
            Type3::Binary => {
                let Some(f) = self.f.set_binary else {
                    return Err(("fmi3SetBinary (the FMU does not export it)", REFUSED));
                };
                let bytes = vals
                    .iter()
                    .map(|v| match v {
                        Val::T(t) => unhex(t),
                        _ => None,
                    })
                    .collect::<Option<Vec<Vec<u8>>>>()
                    .ok_or(("fmi3SetBinary (a value that is not hex digits)", REFUSED))?;
                let sizes: Vec<usize> = bytes.iter().map(Vec::len).collect();
                let ptrs: Vec<*const u8> = bytes.iter().map(|b| b.as_ptr()).collect();
                // SAFETY: a live instance; `vrs`, `sizes` and `ptrs` are the
                // lengths passed, each pointer to `sizes[k]` live bytes.
                let s = unsafe {
                    f(
                        c,
                        vrs.as_ptr(),
                        vrs.len(),
                        sizes.as_ptr(),
                        ptrs.as_ptr(),
                        ptrs.len(),
                    )
                };
                if !super::common::succeeded(s) {
                    return Err(("fmi3SetBinary", s));
                }
                Ok(())
            }
        }
    }
}

/// The FMU's value references of one FMI 3.0 type in a batch: each array
/// once, where its elements start among the values, and how many of its
/// elements the batch names.
#[derive(Default)]
struct Group {
    vrs: Vec<u32>,
    /// Where the array's values start, and its length.
    at: HashMap<u32, (usize, usize)>,
    /// The distinct elements of each array the batch names.
    named: HashMap<u32, std::collections::HashSet<usize>>,
    n: usize,
}

/// Where a requested value is: its group, the FMU's value reference, the
/// element.
type Place = (usize, u32, usize);

/// The batch `vrs` (the view's value references) grouped by FMI 3.0 type;
/// value references the view does not translate are Float64/Int32/…
/// scalars whose type `direct` gives.
fn groups(
    elements: &HashMap<u32, Element3>,
    vrs: &[u32],
    direct: Type3,
) -> (Vec<(Type3, Group)>, Vec<Place>) {
    let mut out: Vec<(Type3, Group)> = Vec::new();
    // Per requested value: (group, the FMU's value reference, element).
    let mut places = Vec::with_capacity(vrs.len());
    for &vr in vrs {
        let (ty, fvr, index, len) = match elements.get(&vr) {
            Some(e) => (e.ty, e.vr, e.index, e.len),
            None => (direct, vr, 0, 1),
        };
        let g = match out.iter().position(|(t, _)| *t == ty) {
            Some(g) => g,
            None => {
                out.push((ty, Group::default()));
                out.len() - 1
            }
        };
        let group = &mut out[g].1;
        if !group.at.contains_key(&fvr) {
            group.at.insert(fvr, (group.n, len));
            group.vrs.push(fvr);
            group.n += len;
        }
        group.named.entry(fvr).or_default().insert(index);
        places.push((g, fvr, index));
    }
    (out, places)
}

impl Api3 {
    /// Read the view's value references `vrs` (`direct`: the type of those
    /// the view does not translate), value `k` into `out[k]`.
    pub(crate) fn get_values(
        &mut self,
        c: *mut c_void,
        elements: &HashMap<u32, Element3>,
        vrs: &[u32],
        direct: Type3,
        out: &mut [Val],
    ) -> Result<(), Failed> {
        let (groups, places) = groups(elements, vrs, direct);
        let mut read = Vec::with_capacity(groups.len());
        for (ty, g) in &groups {
            read.push(self.read(c, *ty, &g.vrs, g.n)?);
        }
        for (o, &(g, fvr, index)) in out.iter_mut().zip(&places) {
            *o = read[g][groups[g].1.at[&fvr].0 + index].clone();
        }
        Ok(())
    }

    /// Write `vals` to the view's value references `vrs`; an array of which
    /// only some elements are named is read first, so that the others keep
    /// their values.
    pub(crate) fn set_values(
        &mut self,
        c: *mut c_void,
        elements: &HashMap<u32, Element3>,
        vrs: &[u32],
        direct: Type3,
        vals: &[Val],
    ) -> Result<(), Failed> {
        let (groups, places) = groups(elements, vrs, direct);
        let mut all = Vec::with_capacity(groups.len());
        for (ty, g) in &groups {
            let partial = g.vrs.iter().any(|v| g.named[v].len() < g.at[v].1);
            all.push(if partial {
                self.read(c, *ty, &g.vrs, g.n)?
            } else {
                (0..g.n).map(|_| Val::I(0)).collect()
            });
        }
        for (v, &(g, fvr, index)) in vals.iter().zip(&places) {
            all[g][groups[g].1.at[&fvr].0 + index] = v.clone();
        }
        for ((ty, g), vals) in groups.iter().zip(&all) {
            self.write(c, *ty, &g.vrs, vals)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binary_values_round_trip_through_hex() {
        let bytes = [0u8, 1, 0xab, 0xff];
        assert_eq!(hex(&bytes), b"0001abff");
        assert_eq!(unhex(b"0001ABff").unwrap(), bytes);
        assert_eq!(unhex(b"0x0a").unwrap(), [10]);
        assert_eq!(unhex(b"abc"), None);
        assert_eq!(unhex(b"zz"), None);
        assert_eq!(unhex(b"").unwrap(), Vec::<u8>::new());
    }

    #[test]
    fn a_batch_is_grouped_by_type_with_each_array_once() {
        let el = |ty, vr, index, len| Element3 {
            ty,
            vr,
            index,
            len,
            array: (len > 1).then(|| ("a".to_string(), vec![len])),
        };
        let elements: HashMap<u32, Element3> = [
            (100, el(Type3::UInt8, 7, 2, 3)),
            (101, el(Type3::UInt8, 7, 0, 3)),
            (5, el(Type3::Float32, 5, 0, 1)),
        ]
        .into_iter()
        .collect();
        let (groups, places) = groups(&elements, &[1, 100, 5, 101, 2], Type3::Float64);
        let types: Vec<Type3> = groups.iter().map(|(t, _)| *t).collect();
        assert_eq!(types, [Type3::Float64, Type3::UInt8, Type3::Float32]);
        assert_eq!(groups[0].1.vrs, [1, 2]);
        assert_eq!(groups[1].1.vrs, [7]);
        assert_eq!(groups[1].1.n, 3);
        assert_eq!(
            places,
            [(0, 1, 0), (1, 7, 2), (2, 5, 0), (1, 7, 0), (0, 2, 0)]
        );
        // Two of the array's three elements: a set must read it first.
        assert_eq!(groups[1].1.named[&7].len(), 2);
        // Named twice, one element still missing: still partial.
        let (again, _) = super::groups(&elements, &[100, 100, 101], Type3::Float64);
        assert_eq!(again[0].1.named[&7].len(), 2);
    }
}
