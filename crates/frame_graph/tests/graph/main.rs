//! Integration tests of the frame graph, in one binary (wgpu style): compile (order, pruning,
//! aliasing, ping-pong, Modify chains, frame data, buffer classes), the pass registry, one test
//! per error kind, DOT output, and execution on a real adapter.

mod compile;
mod dot;
mod errors;
mod gpu;
mod mock;
mod registry;
