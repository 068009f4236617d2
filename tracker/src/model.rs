//! (being written: search/model helper)
