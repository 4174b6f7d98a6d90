//! Names of the library's enumerated values (crack models, conventions,
//! breathing models, fault classes, speed profiles, ...): each enum derives
//! `clap::ValueEnum`, which is the one table of its names, and these
//! functions read a name into the typed value and write it back, so that a
//! scenario file, a flag and a truth record spell a value the same way. An
//! unknown name is an [`Error::UnknownName`] that lists the known ones.

use clap::ValueEnum;

use crate::error::{Error, Result};

/// The value named `name`; `field` is the library's name of the input that
/// gave it (an edge renames it, [`Error::renamed`]).
pub fn parse<T: ValueEnum>(field: &str, name: &str) -> Result<T> {
    T::from_str(name, false).map_err(|_| {
        let known = all::<T>();
        let known: Vec<&str> = known.iter().map(String::as_str).collect();
        Error::unknown(field, name, &known)
    })
}

/// The name of `value` as [`parse`] reads it.
pub fn name<T: ValueEnum>(value: &T) -> String {
    value
        .to_possible_value()
        .map(|p| p.get_name().to_string())
        .unwrap_or_default()
}

/// Every name, in the order of the enum's variants.
pub fn all<T: ValueEnum>() -> Vec<String> {
    T::value_variants().iter().map(name).collect()
}
