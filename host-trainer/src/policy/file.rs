//! The policy file: a whole motor-primitive policy as versioned JSON.
//!
//! ```json
//! {
//!   "format": "motor-primitive-policy",
//!   "version": 1,
//!   "constants": { "alpha_g": 25.0, "beta_g": 6.25, "alpha_z": 8.333333, "tau": 0.25, "dt": 0.002 },
//!   "kernels": 31,
//!   "coupling_kernels": 0,
//!   "dofs": [ { "name": "shoulder", "start": 0.0, "goal": 1.0, "amplitude": 0.0, "weights": [ … 31 values … ] } ],
//!   "external": [],
//!   "kappa": [],
//!   "delta": []
//! }
//! ```
//!
//! - `constants` are those of eq. 3.3 and the canonical system; `tau` is `τ` in
//!   1/s and the nominal duration of the movement is `0.5 / τ` seconds, the span
//!   its kernels cover (see `firmware_core::basis`).
//! - `dofs[k]`: one transformation system per degree of freedom, `weights` has
//!   `kernels` entries; optional `start_velocity` (unit/s, 0 when absent) for
//!   a movement that starts moving, and optional `final_velocity` (unit/s,
//!   0 when absent), the velocity of a moving goal for a movement that ends
//!   moving (Mülling et al. 2013; see `firmware_core::DofParams`); each is
//!   written only when it is not 0, so a policy from rest to rest reads the
//!   same in builds that predate them.
//! - `external[e]`: the expected-external-state primitives `ȳ` (eq. 3.12), same
//!   fields; empty for an uncoupled policy.
//! - `kappa[k][j][e]`, `delta[k][j][e]`: coupling gains of dof `k`, coupling
//!   kernel `j`, external dimension `e` (eq. 3.13); empty for an uncoupled policy.
//!
//! Numbers are written as the shortest decimal that reads back as the same
//! `f32`, so a file round-trips bit for bit. The same policy has a compact
//! wire form, the postcard policy image ([`super::image`]).

use firmware_core::{
    DmpConstants, DofParams, HostParams, HostPolicy, PolicyError, PolicyShape,
    HOST_COUPLING_KERNELS, HOST_DOFS, HOST_EXT_DIMS, HOST_KERNELS,
};
use serde::{Deserialize, Serialize};

/// The `format` tag of a policy file.
pub const FORMAT: &str = "motor-primitive-policy";
/// The version this build writes and reads.
pub const VERSION: u32 = 1;

/// One transformation system in a policy file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemEntry {
    /// Name of the degree of freedom or external variable.
    pub name: String,
    /// Start position.
    pub start: f32,
    /// Goal.
    pub goal: f32,
    /// Amplitude modifier `a`.
    pub amplitude: f32,
    /// Shape weights.
    pub weights: Vec<f32>,
    /// Velocity at the start (unit per second), for a movement that starts
    /// moving; optional, 0 (at rest) when absent, and not written when 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub start_velocity: f32,
    /// Velocity of the goal (unit per second), for a movement that ends
    /// moving; optional, 0 (a fixed goal) when absent, and not written when 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub final_velocity: f32,
}

fn is_zero(v: &f32) -> bool {
    *v == 0.0
}

/// A policy as stored on disk.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicyFile {
    /// Always [`FORMAT`].
    pub format: String,
    /// File layout version, [`VERSION`].
    pub version: u32,
    /// Constants of the dynamical systems.
    pub constants: Constants,
    /// Shape kernels per system.
    pub kernels: u16,
    /// Coupling kernels per dof (0 when uncoupled).
    pub coupling_kernels: u16,
    /// Degrees of freedom.
    pub dofs: Vec<SystemEntry>,
    /// Expected-external-state primitives.
    #[serde(default)]
    pub external: Vec<SystemEntry>,
    /// `κ[dof][coupling kernel][external dim]`.
    #[serde(default)]
    pub kappa: Vec<Vec<Vec<f32>>>,
    /// `δ[dof][coupling kernel][external dim]`.
    #[serde(default)]
    pub delta: Vec<Vec<Vec<f32>>>,
}

/// [`DmpConstants`] with serde, as they appear in the file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Constants {
    /// `α_g`.
    pub alpha_g: f32,
    /// `β_g`.
    pub beta_g: f32,
    /// `α_z`.
    pub alpha_z: f32,
    /// `τ` in 1/s.
    pub tau: f32,
    /// Integration step in seconds.
    pub dt: f32,
}

impl From<DmpConstants> for Constants {
    fn from(c: DmpConstants) -> Self {
        Self {
            alpha_g: c.alpha_g,
            beta_g: c.beta_g,
            alpha_z: c.alpha_z,
            tau: c.tau,
            dt: c.dt,
        }
    }
}

impl From<Constants> for DmpConstants {
    fn from(c: Constants) -> Self {
        Self {
            alpha_g: c.alpha_g,
            beta_g: c.beta_g,
            alpha_z: c.alpha_z,
            tau: c.tau,
            dt: c.dt,
        }
    }
}

/// Why a policy file could not be read or used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PolicyFileError {
    /// The text is not JSON of the policy schema.
    #[error("not a policy file: {0}")]
    Json(#[from] serde_json::Error),
    /// The `format` tag is wrong.
    #[error("`format` is `{0}`, expected `{FORMAT}`")]
    WrongFormat(String),
    /// The version is not one this build reads.
    #[error("policy file version {0} is not supported (this build reads version {VERSION})")]
    UnsupportedVersion(u32),
    /// A list has the wrong length for the shape.
    #[error("`{field}` has {found} entries, expected {expected}")]
    WrongLength {
        /// Path of the field, e.g. `dofs[2].weights`.
        field: String,
        /// Entries needed.
        expected: usize,
        /// Entries found.
        found: usize,
    },
    /// The shape exceeds what the host tools can hold.
    #[error("`{field}` = {found} exceeds the maximum {max}")]
    TooLarge {
        /// The field.
        field: &'static str,
        /// Its value.
        found: usize,
        /// The maximum.
        max: usize,
    },
    /// The core refuses the parameters.
    #[error("invalid policy: {0}")]
    Invalid(#[from] PolicyError),
    /// The wire image could not be written.
    #[error("cannot write the policy image")]
    Image(#[source] protocol::policy::ImageError),
}

impl PolicyFile {
    /// Reads a policy from JSON text and checks it against the core's rules.
    pub fn from_json(text: &str) -> Result<Self, PolicyFileError> {
        let file: PolicyFile = serde_json::from_str(text)?;
        file.to_policy()?;
        Ok(file)
    }

    /// The policy as pretty-printed JSON.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).unwrap_or_default();
        s.push('\n');
        s
    }

    /// Nominal duration of the movement, `0.5 / τ` seconds.
    pub fn duration(&self) -> f64 {
        0.5 / f64::from(self.constants.tau)
    }

    /// Number of control ticks that cover the nominal duration, plus the start.
    pub fn ticks(&self) -> usize {
        sim_harness::ticks_for(self.duration(), tick_period(self.constants.dt))
    }

    /// The runtime shape.
    pub fn shape(&self) -> Result<PolicyShape, PolicyFileError> {
        let cap = HostPolicy::CAPACITY;
        let limit = |field, found: usize, max: u16| {
            if found > usize::from(max) {
                Err(PolicyFileError::TooLarge {
                    field,
                    found,
                    max: usize::from(max),
                })
            } else {
                Ok(found)
            }
        };
        Ok(PolicyShape {
            dofs: limit("dofs", self.dofs.len(), cap.dofs.into())? as u8,
            kernels: limit("kernels", usize::from(self.kernels), cap.kernels)? as u16,
            coupling_kernels: limit(
                "coupling_kernels",
                usize::from(self.coupling_kernels),
                cap.coupling_kernels,
            )? as u16,
            ext_dims: limit("external", self.external.len(), cap.ext_dims.into())? as u8,
        })
    }

    /// The parameters in the core's layout, checked for shape (not yet for values).
    pub fn to_params(&self) -> Result<HostParams, PolicyFileError> {
        if self.format != FORMAT {
            return Err(PolicyFileError::WrongFormat(self.format.clone()));
        }
        if self.version != VERSION {
            return Err(PolicyFileError::UnsupportedVersion(self.version));
        }
        let shape = self.shape()?;
        let mut params = HostParams::zeroed(shape, self.constants.into());
        let kernels = usize::from(self.kernels);
        let fill = |list: &[SystemEntry], out: &mut [DofParams<HOST_KERNELS>], what: &str| {
            for (i, (entry, p)) in list.iter().zip(out.iter_mut()).enumerate() {
                check_len(
                    &format!("{what}[{i}].weights"),
                    entry.weights.len(),
                    kernels,
                )?;
                p.start = entry.start;
                p.goal = entry.goal;
                p.amplitude = entry.amplitude;
                p.weights[..kernels].copy_from_slice(&entry.weights);
                p.start_velocity = entry.start_velocity;
                p.final_velocity = entry.final_velocity;
            }
            Ok::<_, PolicyFileError>(())
        };
        fill(&self.dofs, &mut params.dofs, "dofs")?;
        fill(&self.external, &mut params.expected, "external")?;
        let (coupled, ext) = (usize::from(self.coupling_kernels), self.external.len());
        for (name, gains, out) in [
            ("kappa", &self.kappa, &mut params.kappa),
            ("delta", &self.delta, &mut params.delta),
        ] {
            let dofs = if coupled > 0 { self.dofs.len() } else { 0 };
            check_len(name, gains.len(), dofs)?;
            for (k, per_dof) in gains.iter().enumerate() {
                check_len(&format!("{name}[{k}]"), per_dof.len(), coupled)?;
                for (j, per_kernel) in per_dof.iter().enumerate() {
                    check_len(&format!("{name}[{k}][{j}]"), per_kernel.len(), ext)?;
                    for (e, &g) in per_kernel.iter().enumerate() {
                        out[j][e][k] = g;
                    }
                }
            }
        }
        Ok(params)
    }

    /// A ready-to-run core policy: shape and values checked.
    pub fn to_policy(&self) -> Result<HostPolicy, PolicyFileError> {
        Ok(HostPolicy::new(self.to_params()?)?)
    }

    /// A policy file from core parameters and the names of its systems.
    ///
    /// A shape past the host capacity (which no validated policy has) is
    /// written as far as the capacity holds values, under the shape it
    /// declares, so reading the file back is a typed length error rather
    /// than a panic here.
    pub fn from_params(params: &HostParams, dof_names: &[String], ext_names: &[String]) -> Self {
        let shape = params.shape;
        let kernels = usize::from(shape.kernels).min(HOST_KERNELS);
        let entries = |systems: &[DofParams<HOST_KERNELS>], names: &[String], count: usize| {
            systems
                .iter()
                .take(count)
                .enumerate()
                .map(|(i, p)| SystemEntry {
                    name: names.get(i).cloned().unwrap_or_else(|| format!("q{i}")),
                    start: p.start,
                    goal: p.goal,
                    amplitude: p.amplitude,
                    weights: p.weights[..kernels].to_vec(),
                    start_velocity: p.start_velocity,
                    final_velocity: p.final_velocity,
                })
                .collect()
        };
        let (dofs, coupled, ext) = (
            usize::from(shape.dofs).min(HOST_DOFS),
            usize::from(shape.coupling_kernels).min(HOST_COUPLING_KERNELS),
            usize::from(shape.ext_dims).min(HOST_EXT_DIMS),
        );
        let gains =
            |g: &[[[f32; HOST_DOFS]; HOST_EXT_DIMS]; HOST_COUPLING_KERNELS]| -> Vec<Vec<Vec<f32>>> {
                if coupled == 0 {
                    return Vec::new();
                }
                (0..dofs)
                    .map(|k| {
                        (0..coupled)
                            .map(|j| (0..ext).map(|e| g[j][e][k]).collect())
                            .collect()
                    })
                    .collect()
            };
        Self {
            format: FORMAT.to_string(),
            version: VERSION,
            constants: params.constants.into(),
            kernels: shape.kernels,
            coupling_kernels: shape.coupling_kernels,
            dofs: entries(&params.dofs, dof_names, dofs),
            external: entries(&params.expected, ext_names, ext),
            kappa: gains(&params.kappa),
            delta: gains(&params.delta),
        }
    }
}

/// The control period as the decimal it was written as: `0.002_f32` is
/// 0.0020000000949949 as an `f64`, which would put the thousandth tick past
/// 2 s; its shortest decimal, 0.002, does not.
pub fn tick_period(dt: f32) -> f64 {
    dt.to_string().parse().unwrap_or(f64::from(dt))
}

fn check_len(field: &str, found: usize, expected: usize) -> Result<(), PolicyFileError> {
    if found == expected {
        Ok(())
    } else {
        Err(PolicyFileError::WrongLength {
            field: field.to_string(),
            expected,
            found,
        })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use firmware_core::default_constants;

    #[test]
    fn parameters_of_a_shape_past_the_capacity_are_written_without_panic_and_refused_on_reading() {
        let mut params = sample().to_params().unwrap();
        params.shape = PolicyShape {
            dofs: 200,
            kernels: 1000,
            coupling_kernels: 500,
            ext_dims: 100,
        };
        let file = PolicyFile::from_params(&params, &[], &[]);
        assert_eq!(file.kernels, 1000);
        assert_eq!(
            file.dofs.first().map(|d| d.weights.len()),
            Some(HOST_KERNELS)
        );
        assert!(file.to_params().is_err());
    }

    pub(crate) fn sample() -> PolicyFile {
        let shape = PolicyShape {
            dofs: 2,
            kernels: 4,
            coupling_kernels: 3,
            ext_dims: 2,
        };
        let mut params = HostParams::zeroed(shape, default_constants(1.3));
        let mut n = 0u32;
        params.visit_mut(|_, v| {
            n += 1;
            *v = (n as f32).sqrt() * if n % 2 == 0 { -1.0 } else { 1.0 } / 7.0;
        });
        PolicyFile::from_params(
            &params,
            &["a".into(), "b".into()],
            &["ext_x".into(), "ext_y".into()],
        )
    }

    #[test]
    fn json_round_trip_is_exact() {
        let file = sample();
        let text = file.to_json();
        let back = PolicyFile::from_json(&text).unwrap();
        assert_eq!(back, file);
        assert_eq!(back.to_json(), text);
        assert_eq!(back.to_params().unwrap(), file.to_params().unwrap());
    }

    #[test]
    fn start_velocity_is_optional_and_round_trips() {
        let text = sample().to_json();
        assert!(!text.contains("start_velocity"), "not written when 0");
        let mut file = sample();
        file.dofs[0].start_velocity = -0.37;
        let text = file.to_json();
        let back = PolicyFile::from_json(&text).unwrap();
        assert_eq!(back, file);
        assert_eq!(back.to_params().unwrap().dofs[0].start_velocity, -0.37);
        let bad = text.replace("-0.37", "1e30");
        assert!(matches!(
            PolicyFile::from_json(&bad),
            Err(PolicyFileError::Invalid(
                firmware_core::PolicyError::InvalidStartVelocity(..)
            ))
        ));
    }

    #[test]
    fn shape_errors_name_the_field() {
        let mut file = sample();
        file.dofs[1].weights.pop();
        let e = file.to_params().unwrap_err().to_string();
        assert_eq!(e, "`dofs[1].weights` has 3 entries, expected 4");
        let mut file = sample();
        file.kappa[0][2].push(1.0);
        let e = file.to_params().unwrap_err().to_string();
        assert_eq!(e, "`kappa[0][2]` has 3 entries, expected 2");
        let mut file = sample();
        file.version = 7;
        assert!(matches!(
            file.to_params(),
            Err(PolicyFileError::UnsupportedVersion(7))
        ));
        let mut text = sample().to_json();
        text = text.replace("\"kernels\": 4", "\"kernels\": 4, \"extra\": 1");
        assert!(matches!(
            PolicyFile::from_json(&text),
            Err(PolicyFileError::Json(_))
        ));
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(2000))]
        #[test]
        fn any_finite_f32_survives_json(bits in proptest::num::u32::ANY) {
            let v = f32::from_bits(bits);
            proptest::prop_assume!(v.is_finite());
            let text = serde_json::to_string(&v).unwrap();
            let back: f32 = serde_json::from_str(&text).unwrap();
            proptest::prop_assert_eq!(back.to_bits(), bits);
        }
    }
}
