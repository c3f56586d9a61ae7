//! Files in and out, with no method in them: output folders written whole or not at all
//! ([`output`]), and TOML read with errors that name the file and line ([`toml_file`]).
pub mod output;
pub mod toml_file;
