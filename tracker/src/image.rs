//! (being written: jets helper)
