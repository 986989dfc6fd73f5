//! How the scalar view reaches an FMI 3.0 variable: its own type (the view
//! exchanges Float32 as Real, Int8 … UInt64 as Integer, Binary as hex
//! text) and, for an element of an array, the array's value reference and
//! the element's place in it. The view gives every element a variable of
//! its own (`name[i,j]`, 1-based, row-major as the standard orders array
//! values); the importer reads and writes whole arrays and picks elements.

/// The FMI 3.0 types a view variable can have (clocks are refused).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Type3 {
    Float32,
    Float64,
    Int8,
    UInt8,
    Int16,
    UInt16,
    Int32,
    UInt32,
    Int64,
    UInt64,
    Boolean,
    String,
    Binary,
    Enumeration,
}

impl Type3 {
    /// The element name of the standard (`Float32`, `UInt8`, …).
    pub fn name(self) -> &'static str {
        use Type3::*;
        match self {
            Float32 => "Float32",
            Float64 => "Float64",
            Int8 => "Int8",
            UInt8 => "UInt8",
            Int16 => "Int16",
            UInt16 => "UInt16",
            Int32 => "Int32",
            UInt32 => "UInt32",
            Int64 => "Int64",
            UInt64 => "UInt64",
            Boolean => "Boolean",
            String => "String",
            Binary => "Binary",
            Enumeration => "Enumeration",
        }
    }

    /// The FMI 3.0 function that reads it.
    pub fn getter(self) -> &'static str {
        use Type3::*;
        match self {
            Float32 => "fmi3GetFloat32",
            Float64 => "fmi3GetFloat64",
            Int8 => "fmi3GetInt8",
            UInt8 => "fmi3GetUInt8",
            Int16 => "fmi3GetInt16",
            UInt16 => "fmi3GetUInt16",
            Int32 => "fmi3GetInt32",
            UInt32 => "fmi3GetUInt32",
            Int64 | Enumeration => "fmi3GetInt64",
            UInt64 => "fmi3GetUInt64",
            Boolean => "fmi3GetBoolean",
            String => "fmi3GetString",
            Binary => "fmi3GetBinary",
        }
    }

    /// The range of an integer type (`None` for the others).
    pub fn range(self) -> Option<(i128, i128)> {
        use Type3::*;
        Some(match self {
            Int8 => (i8::MIN.into(), i8::MAX.into()),
            UInt8 => (0, u8::MAX.into()),
            Int16 => (i16::MIN.into(), i16::MAX.into()),
            UInt16 => (0, u16::MAX.into()),
            Int32 => (i32::MIN.into(), i32::MAX.into()),
            UInt32 => (0, u32::MAX.into()),
            Int64 | Enumeration => (i64::MIN.into(), i64::MAX.into()),
            UInt64 => (0, u64::MAX.into()),
            _ => return None,
        })
    }

    /// Whether every value of `self` is a value of `to` (Float32 into
    /// Float64, an integer type into one whose range holds it): the
    /// conversions a connection may ask for.
    pub fn converts_losslessly_to(self, to: Type3) -> bool {
        if self == to {
            return true;
        }
        match (self.range(), to.range()) {
            (Some((a, b)), Some((c, d))) => {
                c <= a && b <= d && self != Type3::Enumeration && to != Type3::Enumeration
            }
            _ => self == Type3::Float32 && to == Type3::Float64,
        }
    }
}

/// Where a view variable lives in its FMI 3.0 FMU.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Element3 {
    pub ty: Type3,
    /// The FMU's value reference (the whole array's, for an element).
    pub vr: u32,
    /// The element's row-major place in the array (0 for a scalar).
    pub index: usize,
    /// The number of elements of the array (1 for a scalar).
    pub len: usize,
    /// For an element of an array: the array's name and shape.
    pub array: Option<(String, Vec<usize>)>,
}

impl Element3 {
    /// Whether the master can pass the view's value reference and value to
    /// the FMU as they are (a Float64, Int32, Boolean or String scalar).
    pub fn is_direct(&self) -> bool {
        self.array.is_none()
            && matches!(
                self.ty,
                Type3::Float64 | Type3::Int32 | Type3::Boolean | Type3::String
            )
    }
}

/// The 1-based, comma-separated subscript of row-major element `index` of
/// an array of this shape (`[2,3]` for index 5 of a 2×3 array).
pub fn subscript(shape: &[usize], mut index: usize) -> String {
    let mut parts = vec![0usize; shape.len()];
    for (p, &n) in parts.iter_mut().zip(shape).rev() {
        *p = index % n.max(1) + 1;
        index /= n.max(1);
    }
    let parts: Vec<String> = parts.iter().map(|p| p.to_string()).collect();
    format!("[{}]", parts.join(","))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subscripts_are_row_major_and_one_based() {
        let all: Vec<String> = (0..6).map(|i| subscript(&[2, 3], i)).collect();
        assert_eq!(all, ["[1,1]", "[1,2]", "[1,3]", "[2,1]", "[2,2]", "[2,3]"]);
        assert_eq!(subscript(&[4], 3), "[4]");
    }

    #[test]
    fn lossless_conversions_widen_only() {
        assert!(Type3::Float32.converts_losslessly_to(Type3::Float64));
        assert!(!Type3::Float64.converts_losslessly_to(Type3::Float32));
        assert!(Type3::UInt8.converts_losslessly_to(Type3::Int16));
        assert!(!Type3::Int8.converts_losslessly_to(Type3::UInt64));
        assert!(Type3::UInt32.converts_losslessly_to(Type3::Int64));
        assert!(!Type3::Int64.converts_losslessly_to(Type3::Float64));
        assert!(!Type3::Int32.converts_losslessly_to(Type3::Enumeration));
    }
}
