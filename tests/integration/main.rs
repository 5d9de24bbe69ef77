//! lightprop's integration tests, in one binary (modules per topic). GPU tests run on whatever
//! adapter the machine has (lavapipe in CI) and fail loudly without one, unless
//! LIGHTPROP_SKIP_GPU_TESTS=1 asks to skip them.

mod accuracy;
mod bricks;
mod cli;
mod convergence;
mod corpus;
mod docs;
mod eye;
mod faults;
mod harness;
mod images;
mod matrix;
mod mesh_files;
mod mixed;
mod multiple;
mod pipelines;
mod plan;
mod scatter;
mod setters;
mod shaders;
mod soft;
mod stability;
mod sweep;
mod targets;
mod viewer;
mod volume;
mod volume_files;
