//! The I/O edge: where frames, files and sockets meet the method. Nothing else in
//! the library opens a file, a device or a socket (tracker/tests/architecture.rs).

pub mod assets;
pub mod load;
pub mod sink;
pub mod source;
