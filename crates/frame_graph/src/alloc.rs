//! Lifetimes over the linearized steps and physical allocation: logical resources with equal
//! resolved descriptors and disjoint lifetimes share one physical texture or buffer.

use crate::compiled::{CompiledResource, Lifetime, PhysicalResource, ResourceScope};
use crate::draft::NodeLevel;

/// What the lifetime pass needs to know about the graph besides its resources.
pub(crate) struct StepInfo<'a> {
    /// Level of each node (node index = step).
    pub levels: &'a [NodeLevel],
    /// The loop's steps (one slice), if there is a loop.
    pub loop_steps: Option<Lifetime>,
    /// The light loop's steps (one sweep), if there is a light loop.
    pub sweep_steps: Option<Lifetime>,
    /// The last step of the frame.
    pub last_step: usize,
}

/// Sets every non-external resource's lifetime. A per-slice use spans the whole loop for
/// resources that must survive across slices (frame scope, carried, accumulated over slices);
/// a per-slice transient spans only its steps inside one slice. Sinks live to the frame's end.
/// The two ends of a carry get the union of their lifetimes (they swap textures).
pub(crate) fn set_lifetimes(
    resources: &mut [CompiledResource],
    accumulated: &[bool],
    carries: &[(usize, usize)],
    steps: &StepInfo<'_>,
) {
    for (index, res) in resources.iter_mut().enumerate() {
        if res.scope == ResourceScope::External {
            continue;
        }
        let spans_loop =
            res.scope == ResourceScope::Frame || res.carried.is_some() || accumulated[index];
        let mut lifetime: Option<Lifetime> = None;
        for &node in res.writer.iter().chain(&res.readers) {
            let own = Lifetime {
                first: node,
                last: node,
            };
            let span = match (steps.levels[node], steps.loop_steps) {
                (NodeLevel::PerSlice, Some(whole)) if spans_loop => whole,
                _ => own,
            };
            lifetime = Some(lifetime.map_or(span, |l| l.union(span)));
        }
        if res.sink {
            lifetime = lifetime.map(|l| Lifetime {
                last: steps.last_step,
                ..l
            });
        }
        // Sweeps run the light loop's steps again: a value that crosses the loop's boundary
        // (written before and read inside, or accumulated inside over the sweeps) must last
        // the whole loop.
        if let (Some(l), Some(whole)) = (lifetime, steps.sweep_steps) {
            let crosses = match res.writer {
                Some(w) if whole.contains(w) => accumulated[index],
                Some(_) => res.readers.iter().any(|&r| whole.contains(r)),
                None => false,
            };
            if crosses {
                lifetime = Some(l.union(whole));
            }
        }
        res.lifetime = lifetime;
    }
    for &(state, next) in carries {
        let joint = match (resources[state].lifetime, resources[next].lifetime) {
            (Some(a), Some(b)) => Some(a.union(b)),
            (a, b) => a.or(b),
        };
        let joint = joint.map(|l| steps.loop_steps.map_or(l, |whole| l.union(whole)));
        resources[state].lifetime = joint;
        resources[next].lifetime = joint;
    }
}

/// Greedy interval assignment in order of first use: each resource takes the lowest-numbered
/// physical resource of an equal descriptor that is free by then, or a new one.
pub(crate) fn assign_physical(resources: &mut [CompiledResource]) -> Vec<PhysicalResource> {
    let mut items: Vec<(usize, Lifetime)> = resources
        .iter()
        .enumerate()
        .filter(|(_, r)| r.resolved.is_some())
        .filter_map(|(i, r)| r.lifetime.map(|l| (i, l)))
        .collect();
    items.sort_by_key(|&(i, l)| (l.first, i));
    let mut physical: Vec<PhysicalResource> = Vec::new();
    let mut busy_until: Vec<usize> = Vec::new();
    for (index, lifetime) in items {
        let Some(desc) = resources[index].resolved else {
            continue;
        };
        let free = (0..physical.len())
            .find(|&p| physical[p].desc == desc && busy_until[p] < lifetime.first);
        let p = free.unwrap_or_else(|| {
            physical.push(PhysicalResource {
                desc,
                bytes: desc.bytes(),
                residents: Vec::new(),
            });
            busy_until.push(0);
            physical.len() - 1
        });
        physical[p].residents.push(index);
        busy_until[p] = lifetime.last;
        resources[index].physical = Some(p);
    }
    physical
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::resource::{PhysicalDesc, ResourceDesc};

    fn texture(name: &str, width: u32, writer: usize, readers: Vec<usize>) -> CompiledResource {
        let format = wgpu::TextureFormat::Rgba8Unorm;
        let size = wgpu::Extent3d {
            width,
            height: 4,
            depth_or_array_layers: 1,
        };
        let resolved = PhysicalDesc::Texture {
            format,
            dimension: wgpu::TextureDimension::D2,
            size,
        };
        CompiledResource {
            name: name.to_owned(),
            desc: ResourceDesc::External,
            resolved: Some(resolved),
            bytes: resolved.bytes(),
            physical: None,
            lifetime: None,
            scope: ResourceScope::Frame,
            carried: None,
            writer: Some(writer),
            readers,
            sink: false,
        }
    }

    #[test]
    fn disjoint_equal_share_and_overlapping_do_not() {
        let levels = [NodeLevel::Frame; 4];
        let steps = StepInfo {
            levels: &levels,
            loop_steps: None,
            sweep_steps: None,
            last_step: 3,
        };
        let mut resources = vec![
            texture("a", 4, 0, vec![1]),
            texture("b", 4, 1, vec![2]),
            texture("c", 4, 2, vec![3]),
            texture("d", 8, 2, vec![3]),
        ];
        set_lifetimes(&mut resources, &[false; 4], &[], &steps);
        let physical = assign_physical(&mut resources);
        let ids: Vec<_> = resources.iter().map(|r| r.physical).collect();
        assert_eq!(ids, vec![Some(0), Some(1), Some(0), Some(2)]);
        assert_eq!(physical.len(), 3);
    }
}
