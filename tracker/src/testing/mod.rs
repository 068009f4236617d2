//! Test and benchmark support, compiled only with the `synthetic` feature.

pub mod synthetic;
