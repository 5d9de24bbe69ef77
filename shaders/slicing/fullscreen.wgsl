// The vertex stage of every fullscreen pass: `vs` draws one triangle covering the viewport.
#include "slicing/frame.wgsl"

@vertex
fn vs(@builtin(vertex_index) vi: u32) -> FullscreenOut {
    return FullscreenOut(fullscreen_position(vi));
}
