//! The one place that creates the wgpu instance, adapter and device, for the CLI, the tests, the
//! benches (headless) and the app (which hands over eframe's device).
//!
//! - Honours `WGPU_BACKEND`, `WGPU_ADAPTER_NAME` and `WGPU_POWER_PREF` (wgpu's own env helpers).
//! - Requests the optional features isovox can use only where the adapter has them, and records
//!   which it got, so each user picks its fallback: `FLOAT32_FILTERABLE` (else the grid is stored
//!   as `Rg16Float`), `ADDRESS_MODE_CLAMP_TO_BORDER` (else clamp-to-edge with an explicit range
//!   test in the shader), `TIMESTAMP_QUERY` (else wall-clock times).
//! - Turns validation and out-of-memory errors into `Result`s through error scopes ([`GpuContext::scoped`]).

use std::sync::Arc;

/// Errors of the GPU layer.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error(
        "no GPU adapter found ({0}); on Linux install Mesa's lavapipe: apt-get install mesa-vulkan-drivers libvulkan1"
    )]
    NoAdapter(String),
    #[error("cannot create the GPU device on '{adapter}': {source}")]
    Device {
        adapter: String,
        #[source]
        source: wgpu::RequestDeviceError,
    },
    #[error("GPU validation error in {what}: {message}")]
    Validation { what: String, message: String },
    #[error("GPU out of memory in {what}")]
    OutOfMemory { what: String },
    #[error("GPU device lost or internal error in {what}: {message}")]
    Internal { what: String, message: String },
    /// `needed` and `limit` are bytes, except for the per-axis limits (`limit_name`
    /// `max_texture_dimension_3d` and `at least 1 voxel per axis`), where they are voxels, and
    /// `max_texture_dimension_2d`, where they are rows.
    #[error("{}", limit_message(what, *needed, *limit, limit_name))]
    Limit {
        what: String,
        needed: u64,
        limit: u64,
        limit_name: &'static str,
    },
    #[error("reading back {what} failed: {message}")]
    Readback { what: String, message: String },
    #[error(transparent)]
    Shader(#[from] crate::shader::ShaderError),
}

/// The text of [`GpuError::Limit`], in the unit of the limit.
fn limit_message(what: &str, needed: u64, limit: u64, limit_name: &str) -> String {
    match limit_name {
        "max_texture_dimension_3d" => format!(
            "{what} has {needed} voxels on an axis; the device allows {limit} ({limit_name})"
        ),
        "at least 1 voxel per axis" => format!("{what}: every axis needs at least 1 voxel"),
        "max_texture_dimension_2d" => {
            format!("{what} takes {needed} texture rows; the device allows {limit} ({limit_name})")
        }
        _ => format!("{what} needs {needed} bytes; the device allows {limit} ({limit_name})"),
    }
}

/// Optional features the device actually has.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OptionalFeatures {
    pub float32_filterable: bool,
    pub clamp_to_border: bool,
    pub timestamps: bool,
}

impl OptionalFeatures {
    /// The wgpu features to request: the wanted ones that the adapter offers.
    pub fn negotiate(available: wgpu::Features) -> (wgpu::Features, Self) {
        let want = wgpu::Features::FLOAT32_FILTERABLE
            | wgpu::Features::ADDRESS_MODE_CLAMP_TO_BORDER
            | wgpu::Features::TIMESTAMP_QUERY;
        let got = available & want;
        (
            got,
            Self {
                float32_filterable: got.contains(wgpu::Features::FLOAT32_FILTERABLE),
                clamp_to_border: got.contains(wgpu::Features::ADDRESS_MODE_CLAMP_TO_BORDER),
                timestamps: got.contains(wgpu::Features::TIMESTAMP_QUERY),
            },
        )
    }
    /// The same, read back from an existing device (e.g. the one eframe created).
    pub fn of_device(device: &wgpu::Device) -> Self {
        Self::negotiate(device.features()).1
    }
}

/// Device, queue and what they can do. Cheap to clone (wgpu handles are reference counted).
#[derive(Clone, Debug)]
pub struct GpuContext {
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    pub features: OptionalFeatures,
    pub limits: wgpu::Limits,
    lost: Arc<std::sync::Mutex<Option<String>>>,
}

impl GpuContext {
    /// A headless device (no surface): CLI, tests, benches.
    pub fn headless() -> Result<Self, GpuError> {
        pollster::block_on(Self::new_async())
    }

    async fn new_async() -> Result<Self, GpuError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = wgpu::util::initialize_adapter_from_env_or_default(&instance, None)
            .await
            .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
        let (required_features, _) = OptionalFeatures::negotiate(adapter.features());
        let adapter_limits = adapter.limits();
        // Ask for what the adapter offers for the sizes we care about (3D textures, storage).
        let required_limits = wgpu::Limits {
            max_texture_dimension_3d: adapter_limits.max_texture_dimension_3d,
            max_storage_buffer_binding_size: adapter_limits.max_storage_buffer_binding_size,
            max_buffer_size: adapter_limits.max_buffer_size,
            max_storage_buffers_per_shader_stage: adapter_limits
                .max_storage_buffers_per_shader_stage
                .min(16),
            max_compute_invocations_per_workgroup: adapter_limits
                .max_compute_invocations_per_workgroup
                .min(256),
            ..wgpu::Limits::default().using_resolution(adapter_limits.clone())
        };
        let info = adapter.get_info();
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("isovox"),
                required_features,
                required_limits,
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::Performance,
                trace: wgpu::Trace::Off,
            })
            .await
            .map_err(|source| GpuError::Device {
                adapter: info.name.clone(),
                source,
            })?;
        Ok(Self::from_parts(adapter, device, queue))
    }

    /// Wraps an adapter/device/queue created elsewhere (eframe's render state).
    pub fn from_parts(adapter: wgpu::Adapter, device: wgpu::Device, queue: wgpu::Queue) -> Self {
        let info = adapter.get_info();
        let features = OptionalFeatures::of_device(&device);
        let limits = device.limits();
        let lost = Arc::new(std::sync::Mutex::new(None));
        let l = lost.clone();
        device.set_device_lost_callback(move |reason, msg| {
            if let Ok(mut g) = l.lock() {
                *g = Some(format!("{reason:?}: {msg}"));
            }
        });
        Self {
            adapter,
            device,
            queue,
            info,
            features,
            limits,
            lost,
        }
    }

    /// Loop iterations the driver allows one shader invocation in all, where it has such a limit:
    /// Mesa's llvmpipe (lavapipe) ends every loop of an invocation once 65535 iterations were
    /// spent over all of them (gallivm's `LP_MAX_TGSI_LOOP_ITERATIONS`), silently. The ray-caster
    /// marches in chunks under it (`raycast::chunk_samples`).
    pub fn loop_iteration_limit(&self) -> Option<u32> {
        self.info.name.contains("llvmpipe").then_some(65535)
    }

    /// Whether pass 1 reads a face patch's control points once per Newton run into private
    /// memory (`PATCH_CACHE` in `shaders/faces.wgsl`): on a CPU adapter (lavapipe), where that
    /// beats fetching them at every iteration; not on a GPU, where the reads hit cache lines and
    /// a private array takes registers.
    pub fn caches_patches(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }

    /// One line naming the adapter: "llvmpipe (LLVM 15.0.6, 256 bits) (Cpu, Vulkan)".
    pub fn describe(&self) -> String {
        format!(
            "{} ({:?}, {:?})",
            self.info.name, self.info.device_type, self.info.backend
        )
    }

    /// Runs `f` inside validation and out-of-memory error scopes and returns their errors as
    /// `Err`. `what` names the operation in the message.
    pub fn scoped<T>(&self, what: &str, f: impl FnOnce() -> T) -> Result<T, GpuError> {
        // A lost device first: wgpu's helpers (`create_buffer_init`) panic on one.
        self.check_lost(what)?;
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let val = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let internal = self.device.push_error_scope(wgpu::ErrorFilter::Internal);
        let out = f();
        let e_int = pollster::block_on(internal.pop());
        let e_val = pollster::block_on(val.pop());
        let e_oom = pollster::block_on(oom.pop());
        if let Some(e) = e_oom {
            let _ = e;
            return Err(GpuError::OutOfMemory {
                what: what.to_string(),
            });
        }
        if let Some(e) = e_val {
            return Err(GpuError::Validation {
                what: what.to_string(),
                message: e.to_string(),
            });
        }
        if let Some(e) = e_int {
            return Err(GpuError::Internal {
                what: what.to_string(),
                message: e.to_string(),
            });
        }
        self.check_lost(what)?;
        Ok(out)
    }

    /// An error if the device has been lost (a non-blocking poll first, which delivers the
    /// device-lost callback of a device destroyed since the last one).
    pub fn check_lost(&self, what: &str) -> Result<(), GpuError> {
        if let Err(e) = self.device.poll(wgpu::PollType::Poll) {
            return Err(GpuError::Internal {
                what: what.to_string(),
                message: e.to_string(),
            });
        }
        match self.lost.lock().ok().and_then(|g| g.clone()) {
            Some(message) => Err(GpuError::Internal {
                what: what.to_string(),
                message,
            }),
            None => Ok(()),
        }
    }

    /// Waits for all submitted work.
    pub fn wait(&self, what: &str) -> Result<(), GpuError> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| GpuError::Internal {
                what: what.to_string(),
                message: e.to_string(),
            })?;
        self.check_lost(what)
    }

    /// Compiles a composed shader module, validation errors as `Err`.
    pub fn shader(&self, name: &str) -> Result<wgpu::ShaderModule, GpuError> {
        let src = crate::shader::compose(name)?;
        self.scoped(&format!("shader '{name}'"), || {
            self.device
                .create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some(name),
                    source: wgpu::ShaderSource::Wgsl(src.into()),
                })
        })
    }

    /// Copies `buffer` (which must have `COPY_SRC`) to the CPU.
    pub fn read_buffer(&self, buffer: &wgpu::Buffer, what: &str) -> Result<Vec<u8>, GpuError> {
        let size = buffer.size();
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = self.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(buffer, 0, &staging, 0, size);
        self.queue.submit([enc.finish()]);
        let slice = staging.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.wait(what)?;
        match rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                return Err(GpuError::Readback {
                    what: what.to_string(),
                    message: e.to_string(),
                });
            }
            Err(e) => {
                return Err(GpuError::Readback {
                    what: what.to_string(),
                    message: e.to_string(),
                });
            }
        }
        let data = slice
            .get_mapped_range()
            .map_err(|e| GpuError::Readback {
                what: what.to_string(),
                message: format!("{e:?}"),
            })?
            .to_vec();
        staging.unmap();
        Ok(data)
    }
}

/// For GPU tests: the headless context, or, outside CI, `None` with a clear message (a missing
/// adapter in CI, where `CI` is set, is a failure).
pub fn test_context() -> Option<GpuContext> {
    match GpuContext::headless() {
        Ok(ctx) => {
            eprintln!("GPU adapter: {}", ctx.describe());
            Some(ctx)
        }
        Err(e) => {
            assert!(
                std::env::var_os("CI").is_none(),
                "CI is set and no GPU adapter is available: {e}"
            );
            eprintln!("skipped: no GPU adapter ({e})");
            None
        }
    }
}
