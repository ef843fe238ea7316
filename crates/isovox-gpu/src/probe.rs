//! Batch evaluation and inversion on the GPU (`shaders/eval.wgsl`): the GPU side of the
//! GPU-vs-CPU agreement tests, and point queries for tools.

use crate::device::{GpuContext, GpuError};
use crate::model::{GpuModel, storage_entry, uniform_entry};
use bytemuck::{Pod, Zeroable};
use glam::DVec3;
use isovox_core::inversion::InversionStatus;
use wgpu::util::DeviceExt;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
struct EvalParams {
    count: u32,
    max_iters: u32,
    max_halvings: u32,
    tol: f32,
}
const _: () = assert!(size_of::<EvalParams>() == 16);

/// GPU evaluation of one parameter: world-space point, Jacobian columns, field value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpuEval {
    pub point: DVec3,
    pub jacobian: [DVec3; 3],
    pub field: f64,
}

/// GPU inversion of one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpuInversion {
    pub uvw: [f64; 3],
    pub distance: f64,
    pub iterations: u32,
    pub status: InversionStatus,
}

/// Newton options for the GPU kernel (f32: tolerances are relative to the model size).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpuNewton {
    pub max_iters: u32,
    pub max_halvings: u32,
    /// Absolute tolerance in model units.
    pub tol: f32,
}

/// The two kernels with their layouts. Long-lived: create once per device.
#[derive(Debug)]
pub struct SplineProbe {
    eval: wgpu::ComputePipeline,
    invert: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
}

impl SplineProbe {
    pub fn new(ctx: &GpuContext, model: &GpuModel) -> Result<Self, GpuError> {
        let dev = &ctx.device;
        let module = ctx.shader("eval")?;
        let constants = model.constants();
        let layout = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("probe"),
            entries: &[
                uniform_entry(0),
                storage_entry(1, true),
                storage_entry(2, false),
                storage_entry(3, true),
                storage_entry(4, false),
            ],
        });
        let pl = dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("probe"),
            bind_group_layouts: &[Some(&model.layout), Some(&layout)],
            immediate_size: 0,
        });
        let mk = |entry: &str| {
            dev.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: Some(&pl),
                module: &module,
                entry_point: Some(entry),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: &constants,
                    ..Default::default()
                },
                cache: None,
            })
        };
        let (eval, invert) = ctx.scoped("creating the probe pipelines", || {
            (mk("eval_points"), mk("invert_points"))
        })?;
        Ok(Self {
            eval,
            invert,
            layout,
        })
    }

    fn run(
        &self,
        ctx: &GpuContext,
        model: &GpuModel,
        pipeline: &wgpu::ComputePipeline,
        params: EvalParams,
        eval_q: &[[f32; 4]],
        inv_q: &[[f32; 4]],
        out_eval: bool,
    ) -> Result<Vec<u8>, GpuError> {
        let dev = &ctx.device;
        let n = params.count as u64;
        let buf = |label: &str, data: &[u8]| {
            let data: &[u8] = if data.is_empty() { &[0u8; 16] } else { data };
            dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: data,
                usage: wgpu::BufferUsages::STORAGE,
            })
        };
        let out = |label: &str, bytes: u64| {
            dev.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: bytes.max(16),
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            })
        };
        let (result, bind_group) = ctx.scoped("running the probe", || {
            let ub = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("probe params"),
                contents: bytemuck::bytes_of(&params),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            let eq = buf("eval queries", bytemuck::cast_slice(eval_q));
            let er = out("eval results", if out_eval { n * 64 } else { 16 });
            let iq = buf("invert queries", bytemuck::cast_slice(inv_q));
            let ir = out("invert results", if out_eval { 16 } else { n * 32 });
            let bg = dev.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("probe"),
                layout: &self.layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: ub.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: eq.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: er.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 3,
                        resource: iq.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 4,
                        resource: ir.as_entire_binding(),
                    },
                ],
            });
            let mut enc = dev.create_command_encoder(&Default::default());
            {
                let mut pass = enc.begin_compute_pass(&Default::default());
                pass.set_pipeline(pipeline);
                pass.set_bind_group(0, &model.bind_group, &[]);
                pass.set_bind_group(1, &bg, &[]);
                pass.dispatch_workgroups((params.count).div_ceil(64), 1, 1);
            }
            ctx.queue.submit([enc.finish()]);
            (if out_eval { er } else { ir }, bg)
        })?;
        drop(bind_group);
        ctx.read_buffer(&result, "probe results")
    }

    /// Evaluates `(block, uvw)` queries; points come back in world coordinates.
    pub fn eval(
        &self,
        ctx: &GpuContext,
        model: &GpuModel,
        queries: &[(usize, [f64; 3])],
    ) -> Result<Vec<GpuEval>, GpuError> {
        let q: Vec<[f32; 4]> = queries
            .iter()
            .map(|(b, u)| [u[0] as f32, u[1] as f32, u[2] as f32, *b as f32])
            .collect();
        let params = EvalParams {
            count: q.len() as u32,
            ..Default::default()
        };
        let bytes = self.run(ctx, model, &self.eval, params, &q, &[], true)?;
        let raw: &[[f32; 16]] = bytemuck::cast_slice(&bytes[..queries.len() * 64]);
        let o = model.packed.origin;
        let v = |a: &[f32]| DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64);
        Ok(raw
            .iter()
            .map(|r| GpuEval {
                point: v(&r[0..3]) + o,
                jacobian: [v(&r[4..7]), v(&r[8..11]), v(&r[12..15])],
                field: r[15] as f64,
            })
            .collect())
    }

    /// Inverts `(block, world point, seed)` queries with the kernel's Newton.
    pub fn invert(
        &self,
        ctx: &GpuContext,
        model: &GpuModel,
        queries: &[(usize, DVec3, [f64; 3])],
        newton: GpuNewton,
    ) -> Result<Vec<GpuInversion>, GpuError> {
        let o = model.packed.origin;
        let mut q = Vec::with_capacity(queries.len() * 2);
        for (b, x, s) in queries {
            let l = *x - o;
            q.push([l.x as f32, l.y as f32, l.z as f32, *b as f32]);
            q.push([s[0] as f32, s[1] as f32, s[2] as f32, 0.0]);
        }
        let params = EvalParams {
            count: queries.len() as u32,
            max_iters: newton.max_iters,
            max_halvings: newton.max_halvings,
            tol: newton.tol,
        };
        let bytes = self.run(ctx, model, &self.invert, params, &[], &q, false)?;
        let raw: &[[u32; 8]] = bytemuck::cast_slice(&bytes[..queries.len() * 32]);
        Ok(raw
            .iter()
            .map(|r| GpuInversion {
                uvw: [
                    f32::from_bits(r[0]) as f64,
                    f32::from_bits(r[1]) as f64,
                    f32::from_bits(r[2]) as f64,
                ],
                distance: f32::from_bits(r[3]) as f64,
                iterations: r[4],
                status: match r[5] {
                    0 => InversionStatus::Inside,
                    1 => InversionStatus::Outside,
                    _ => InversionStatus::NotConverged,
                },
            })
            .collect())
    }
}
