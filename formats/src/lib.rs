//! Readers and writers for every mimic file format (see `SPEC.md`).
