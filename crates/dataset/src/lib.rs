//! The offline dataset's file format (safetensors): schema, writer, reader and validation.
//!
//! This crate is a placeholder in the workspace's crate graph; a later issue fills it.
#![warn(missing_docs)]
