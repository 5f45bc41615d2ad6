//! Enum ↔ string, once: the serde names of an enum's unit variants (`#[serde(rename_all =
//! "snake_case")]`, aliases included) are its only spelling. [`parse_name`] reads a name through
//! the enum's derived `Deserialize`, [`name_of`] writes it through its derived `Serialize`, and
//! [`impl_names!`](crate::impl_names) turns the pair into `FromStr` + `Display`.

use std::fmt;

use serde::de::{self, DeserializeOwned, IntoDeserializer};
use serde::ser::{self, Impossible, Serialize};
use thiserror::Error;

/// A string that is none of an enum's names: the kind of thing it should name, the value, and
/// the names accepted (in declaration order).
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("unknown {kind} `{value}` (expected {})", one_of(expected))]
pub struct UnknownName {
    pub kind: &'static str,
    pub value: String,
    pub expected: Vec<&'static str>,
}

/// `a`, `a or b`, `a, b or c`.
pub fn one_of(names: &[&str]) -> String {
    match names.split_last() {
        None => "nothing".to_string(),
        Some((last, [])) => last.to_string(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
    }
}

/// The variant named `s` (a serde name of `T`), or [`UnknownName`] naming `kind`, `s` and the
/// accepted names. An empty alias (`#[serde(alias = "")]`) is accepted but not listed.
pub fn parse_name<T: DeserializeOwned>(kind: &'static str, s: &str) -> Result<T, UnknownName> {
    let d: de::value::StrDeserializer<'_, NameError> = s.into_deserializer();
    T::deserialize(d).map_err(|e| UnknownName {
        kind,
        value: s.to_string(),
        expected: e.0.iter().copied().filter(|n| !n.is_empty()).collect(),
    })
}

/// The serde name of a unit variant.
///
/// # Panics
/// If `v` does not serialize as a unit variant (a programming error: only the enums of
/// [`impl_names!`](crate::impl_names) are passed here, and their tests name every variant).
pub fn name_of<T: Serialize + ?Sized>(v: &T) -> &'static str {
    match v.serialize(NameOf) {
        Ok(name) => name,
        Err(NameError(_)) => panic!("name_of: {} is not a unit variant", std::any::type_name::<T>()),
    }
}

/// `FromStr` (error [`UnknownName`], or `String` for callers that still need a string) and
/// `Display` of an enum through its serde names ([`parse_name`], [`name_of`]).
#[macro_export]
macro_rules! impl_names {
    (@display $t:ty) => {
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str($crate::names::name_of(self))
            }
        }
    };
    ($t:ty, $kind:literal) => {
        impl std::str::FromStr for $t {
            type Err = $crate::names::UnknownName;
            fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
                $crate::names::parse_name($kind, s)
            }
        }
        $crate::impl_names!(@display $t);
    };
}

/// The (de)serializer error of this module: the names a failed [`parse_name`] expected.
#[derive(Debug)]
struct NameError(&'static [&'static str]);

impl fmt::Display for NameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "not a unit variant (expected {})", one_of(self.0))
    }
}

impl std::error::Error for NameError {}

impl de::Error for NameError {
    fn custom<M: fmt::Display>(_: M) -> Self {
        NameError(&[])
    }
    fn unknown_variant(_: &str, expected: &'static [&'static str]) -> Self {
        NameError(expected)
    }
}

impl ser::Error for NameError {
    fn custom<M: fmt::Display>(_: M) -> Self {
        NameError(&[])
    }
}

/// A serializer that accepts a unit variant only and returns its name.
struct NameOf;

/// The methods of [`NameOf`] for everything that is not a unit variant.
macro_rules! not_a_name {
    ($($f:ident($($t:ty),*);)*) => {
        $(fn $f(self, $(_: $t),*) -> Result<&'static str, NameError> { Err(NameError(&[])) })*
    };
}

impl ser::Serializer for NameOf {
    type Ok = &'static str;
    type Error = NameError;
    type SerializeSeq = Impossible<&'static str, NameError>;
    type SerializeTuple = Impossible<&'static str, NameError>;
    type SerializeTupleStruct = Impossible<&'static str, NameError>;
    type SerializeTupleVariant = Impossible<&'static str, NameError>;
    type SerializeMap = Impossible<&'static str, NameError>;
    type SerializeStruct = Impossible<&'static str, NameError>;
    type SerializeStructVariant = Impossible<&'static str, NameError>;

    fn serialize_unit_variant(self, _: &'static str, _: u32, variant: &'static str) -> Result<&'static str, NameError> {
        Ok(variant)
    }

    not_a_name! {
        serialize_bool(bool); serialize_i8(i8); serialize_i16(i16); serialize_i32(i32); serialize_i64(i64);
        serialize_u8(u8); serialize_u16(u16); serialize_u32(u32); serialize_u64(u64);
        serialize_f32(f32); serialize_f64(f64); serialize_char(char); serialize_str(&str);
        serialize_bytes(&[u8]); serialize_none(); serialize_unit(); serialize_unit_struct(&'static str);
    }

    fn serialize_some<T: Serialize + ?Sized>(self, _: &T) -> Result<&'static str, NameError> {
        Err(NameError(&[]))
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: &T,
    ) -> Result<&'static str, NameError> {
        Err(NameError(&[]))
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<&'static str, NameError> {
        Err(NameError(&[]))
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Self::SerializeSeq, NameError> {
        Err(NameError(&[]))
    }
    fn serialize_tuple(self, _: usize) -> Result<Self::SerializeTuple, NameError> {
        Err(NameError(&[]))
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Self::SerializeTupleStruct, NameError> {
        Err(NameError(&[]))
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, NameError> {
        Err(NameError(&[]))
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, NameError> {
        Err(NameError(&[]))
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Self::SerializeStruct, NameError> {
        Err(NameError(&[]))
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, NameError> {
        Err(NameError(&[]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
    #[serde(rename_all = "snake_case")]
    enum Colour {
        DeepRed,
        #[serde(alias = "")]
        Blue,
    }
    crate::impl_names!(Colour, "colour");

    #[test]
    fn names_round_trip_and_errors_name_the_kind_value_and_choices() {
        for c in [Colour::DeepRed, Colour::Blue] {
            assert_eq!(c.to_string().parse::<Colour>(), Ok(c));
        }
        assert_eq!(name_of(&Colour::DeepRed), "deep_red");
        assert_eq!("".parse::<Colour>(), Ok(Colour::Blue), "an empty alias is a name");
        let e = "green".parse::<Colour>().unwrap_err();
        assert_eq!(e, UnknownName { kind: "colour", value: "green".into(), expected: vec!["deep_red", "blue"] });
        assert_eq!(e.to_string(), "unknown colour `green` (expected deep_red or blue)");
        assert_eq!(one_of(&["a", "b", "c"]), "a, b or c");
        assert_eq!(one_of(&["a"]), "a");
    }

    /// Every variant of every enum named here prints and parses back, its printed name is its
    /// serde name, and a bad name is refused with the kind, the value and the choices.
    #[test]
    fn every_enum_round_trips() {
        use crate::config::{Interpolation, LawKind};
        use crate::platform::PlatformKind;
        use crate::shapes::ShapeKind;
        use crate::sim::YawModel;
        fn check<T>(all: &[T], names: &[&str])
        where
            T: Copy + PartialEq + fmt::Debug + fmt::Display + std::str::FromStr + Serialize,
            T::Err: fmt::Debug,
        {
            assert_eq!(all.len(), names.len());
            for (v, n) in all.iter().zip(names) {
                assert_eq!(v.to_string(), *n);
                assert_eq!(name_of(v), *n);
                assert_eq!(n.parse::<T>().unwrap(), *v);
                assert_eq!(serde_json::to_value(v).unwrap(), serde_json::json!(n));
            }
        }
        check(&ShapeKind::ALL, &["random", "grid", "ring", "line"]);
        check(&YawModel::ALL, &["wrapped", "linear"]);
        check(&LawKind::ALL, &["tracking", "gain"]);
        check(&Interpolation::ALL, &["natural_cubic", "pchip"]);
        check(&PlatformKind::ALL, &["single_integrator", "omni", "diff_drive_payload"]);

        let shape = "blob".parse::<ShapeKind>().unwrap_err();
        assert_eq!(shape.to_string(), "unknown shape `blob` (expected random, grid, ring or line)");
        assert_eq!(shape.expected, ["random", "grid", "ring", "line"]);
        let law = "fast".parse::<LawKind>().unwrap_err();
        assert_eq!(law, UnknownName { kind: "law", value: "fast".into(), expected: vec!["tracking", "gain"] });
        assert_eq!(law.to_string(), "unknown law `fast` (expected tracking or gain)");
        assert_eq!(
            "spiral".parse::<YawModel>().unwrap_err().to_string(),
            "unknown yaw model `spiral` (expected wrapped or linear)"
        );
        assert_eq!(
            "cubic".parse::<Interpolation>().unwrap_err().to_string(),
            "unknown interpolation `cubic` (expected natural_cubic or pchip)"
        );
        assert_eq!("".parse::<Interpolation>(), Ok(Interpolation::MISSION_UNSET));
        assert_eq!(
            "tank".parse::<PlatformKind>().unwrap_err().to_string(),
            "every agent: platform.kind = `tank`: unknown platform kind \
             (expected single_integrator, omni or diff_drive_payload)"
        );
    }

    #[test]
    #[should_panic(expected = "not a unit variant")]
    fn name_of_a_non_variant_panics() {
        name_of(&3_u8);
    }
}
