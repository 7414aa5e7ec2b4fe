//! Which screen-space effects a scene calls for ([`Effects`]), so a renderer
//! pays only for those.
//!
//! Sources, in the order [`Effects::for_file`] tries them:
//! 1. a sidecar TOML file next to the scene, `<stem>.effects.toml`;
//! 2. a `"sao_effects"` object in the glTF's default-scene extras, then in
//!    its asset extras;
//! 3. the default: AO at the scene's suggested radius, nothing else.
//!
//! Procedural scenes declare theirs in code ([`Effects::for_procedural`]).
//! Both file forms share one schema (TOML shown; the JSON object has the
//! same keys):
//!
//! ```toml
//! [ao]                  # ambient obscurance (SAO); absent = off
//! radius = 0.5          # world units of the scene, finite and > 0
//! bent_normals = true   # optional, default false
//!
//! [environment]         # environment lighting; absent = off
//! name = "studio"       # one of Environment::NAMES
//! intensity = 1.0       # optional, default 1, finite, 0..=100
//! ```
//!
//! An empty file, or `none = true` alone, asks for no effect. Unknown
//! effects, unknown fields and bad values are [`EffectsError`]s naming the
//! effect, the field and the file; nothing here panics on input.
//!
//! Files are opened once each (see [`Effects::for_file`]): the sidecar must
//! be a regular file, not a symbolic link, and at most
//! [`SIDECAR_MAX_BYTES`]; errors never quote the file (a syntax error gives
//! the line and column, and a name or value written in the file is quoted
//! only up to [`QUOTE_MAX_CHARS`] characters, control characters escaped).
//! [`EffectsOverride`] (parsed from a `--effects` flag) changes any of it.

use crate::Scene;
use crate::fsopen::{self, Links};
use serde_json::{Map, Value};
use std::path::{Path, PathBuf};

/// The largest sidecar file read (1 MiB; a declaration is a few lines).
pub const SIDECAR_MAX_BYTES: u64 = 1 << 20;

/// The most characters of a name or value from a file that an error quotes.
pub const QUOTE_MAX_CHARS: usize = 40;

/// At most [`QUOTE_MAX_CHARS`] characters of `s`, control characters escaped.
fn quote(s: &str) -> String {
    let mut out: String = s
        .chars()
        .take(QUOTE_MAX_CHARS)
        .flat_map(|c| {
            let escaped: Vec<char> = if c.is_control() {
                c.escape_debug().collect()
            } else {
                vec![c]
            };
            escaped
        })
        .collect();
    if s.chars().nth(QUOTE_MAX_CHARS).is_some() {
        out.push('…');
    }
    out
}

/// The effects a scene calls for. `Effects::default()` is none at all.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Effects {
    /// Ambient obscurance, when on.
    pub ao: Option<AoEffect>,
    /// Environment lighting, when on.
    pub environment: Option<EnvironmentEffect>,
}

/// Ambient obscurance parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AoEffect {
    /// Sampling radius in the scene's world units; finite and > 0.
    pub radius: f32,
    /// Also compute bent normals (used by environment lighting). Default false.
    pub bent_normals: bool,
}

/// Environment lighting parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvironmentEffect {
    /// Which environment lights the scene.
    pub environment: Environment,
    /// Multiplies the environment's radiance; finite, 0..=100. Default 1.
    pub intensity: f32,
}

/// The named environments a scene may ask for (the renderer generates them
/// in code).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Environment {
    /// An outdoor sky: blue above, bright towards a sun, brown ground below.
    Sky,
    /// A studio: grey walls, a large soft key light and a dimmer fill.
    Studio,
}

impl Environment {
    /// Every environment.
    pub const ALL: [Environment; 2] = [Self::Sky, Self::Studio];
    /// Their names, as files spell them.
    pub const NAMES: [&'static str; 2] = ["sky", "studio"];

    /// The name files use.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// The environment called `name`, if any.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|e| e.name() == name)
    }
}

/// What can be wrong with a declaration of effects. `origin` names the file
/// (or `--effects`, or `code`) it came from.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EffectsError {
    /// The sidecar or glTF file could not be read (missing, a symbolic
    /// link, not a regular file, ...).
    #[error("cannot read effects from {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is larger than the effects reader accepts.
    #[error("cannot read effects from {path}: {bytes} bytes exceed the limit of {limit}")]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its size.
        bytes: u64,
        /// The cap ([`SIDECAR_MAX_BYTES`] for a sidecar).
        limit: u64,
    },
    /// The text is not valid TOML / JSON / glTF.
    #[error("{origin}: cannot parse effects: {message}")]
    Syntax {
        /// Where the declaration came from.
        origin: String,
        /// The parser's message.
        message: String,
    },
    /// An effect this renderer does not know.
    #[error("{origin}: unknown effect `{effect}` (known: ao, environment, none)")]
    UnknownEffect {
        /// Where the declaration came from.
        origin: String,
        /// The name as written.
        effect: String,
    },
    /// A field the effect does not have.
    #[error("{origin}: effect `{effect}` has no field `{field}`")]
    UnknownField {
        /// Where the declaration came from.
        origin: String,
        /// The effect.
        effect: &'static str,
        /// The field as written.
        field: String,
    },
    /// A field (or the effect itself) holds a value out of range or of the wrong type.
    #[error("{origin}: effect `{effect}`, field `{field}` = {value}: must be {valid}")]
    BadValue {
        /// Where the declaration came from.
        origin: String,
        /// The effect.
        effect: &'static str,
        /// The field (`""` for the effect's own value).
        field: &'static str,
        /// The value as written.
        value: String,
        /// What is accepted.
        valid: &'static str,
    },
    /// An environment name that is not in [`Environment::NAMES`].
    #[error("{origin}: effect `environment`: unknown environment `{name}` (known: sky, studio)")]
    UnknownEnvironment {
        /// Where the declaration came from.
        origin: String,
        /// The name as written.
        name: String,
    },
}

type Result<T> = std::result::Result<T, EffectsError>;

impl Effects {
    /// No effects at all (plain shading).
    pub fn none() -> Self {
        Self::default()
    }

    /// What a scene without a declaration gets: AO at its suggested radius
    /// (falling back to 1 if that radius is unusable), nothing else.
    pub fn default_for(scene: &Scene) -> Self {
        let radius = if scene.ao_radius.is_finite() && scene.ao_radius > 0.0 {
            scene.ao_radius
        } else {
            1.0
        };
        Self {
            ao: Some(AoEffect {
                radius,
                bent_normals: false,
            }),
            environment: None,
        }
    }

    /// The effects the procedural scene `name` declares in code (the default
    /// for a name it does not know). The simple test scenes use the studio,
    /// the courtyard the sky; all of them ask for bent normals.
    pub fn for_procedural(name: &str, scene: &Scene) -> Self {
        let env = match name {
            "courtyard" => Environment::Sky,
            "plane" | "box_on_plane" | "sphere_on_plane" | "inside_corner" | "crease"
            | "thin_wall" | "fence" => Environment::Studio,
            _ => return Self::default_for(scene),
        };
        let mut e = Self::default_for(scene);
        if let Some(ao) = &mut e.ao {
            ao.bent_normals = true;
        }
        e.environment = Some(EnvironmentEffect {
            environment: env,
            intensity: 1.0,
        });
        e
    }

    /// Checks every field (for values built in code or by overrides).
    pub fn validate(&self, origin: &str) -> Result<()> {
        if let Some(ao) = &self.ao {
            check_range(origin, "ao", "radius", ao.radius, RADIUS_VALID, |r| r > 0.0)?;
        }
        if let Some(env) = &self.environment {
            check_range(
                origin,
                "environment",
                "intensity",
                env.intensity,
                INTENSITY_VALID,
                |i| (0.0..=100.0).contains(&i),
            )?;
        }
        Ok(())
    }

    /// The sidecar file [`Self::for_file`] looks for: `<dir>/<stem>.effects.toml`.
    pub fn sidecar_path(scene_path: &Path) -> PathBuf {
        let stem = scene_path.file_stem().unwrap_or_default().to_string_lossy();
        scene_path.with_file_name(format!("{stem}.effects.toml"))
    }

    /// The effects of a scene file (or folder): its sidecar if there is
    /// one, else a glTF's extras, else [`Self::default_for`]`(scene)`.
    ///
    /// The sidecar is opened once, by its name beside the scene (so inside
    /// the scene's folder), without following a symbolic link and without
    /// blocking; it must be a regular file of at most [`SIDECAR_MAX_BYTES`].
    /// Only a sidecar that does not exist falls through to the extras; a
    /// link, a FIFO or a device there is an [`EffectsError::Read`].
    pub fn for_file(scene_path: &Path, scene: &Scene) -> Result<Self> {
        let sidecar = Self::sidecar_path(scene_path);
        match fsopen::open_regular(&sidecar, Links::Refuse) {
            Ok(opened) => Self::from_opened_toml(&sidecar, opened),
            // Only a glTF has extras; a folder or an STL, OBJ or PLY file has none.
            Err(e) if e.kind() == std::io::ErrorKind::NotFound && !is_gltf(scene_path) => {
                Ok(Self::default_for(scene))
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                Ok(Self::from_gltf_file(scene_path)?.unwrap_or_else(|| Self::default_for(scene)))
            }
            Err(source) => Err(EffectsError::Read {
                path: sidecar,
                source,
            }),
        }
    }

    /// Reads a TOML declaration from `path`, opened as [`Self::for_file`]
    /// opens a sidecar (once, no link, a regular file, size-capped).
    pub fn from_toml_file(path: &Path) -> Result<Self> {
        let opened =
            fsopen::open_regular(path, Links::Refuse).map_err(|source| EffectsError::Read {
                path: path.to_path_buf(),
                source,
            })?;
        Self::from_opened_toml(path, opened)
    }

    fn from_opened_toml(path: &Path, opened: fsopen::Opened) -> Result<Self> {
        let bytes = read_capped(path, opened, SIDECAR_MAX_BYTES)?;
        let origin = path.display().to_string();
        let text = String::from_utf8(bytes).map_err(|e| EffectsError::Syntax {
            origin: origin.clone(),
            message: format!("not UTF-8 (at byte {})", e.utf8_error().valid_up_to()),
        })?;
        Self::from_toml_str(&text, &origin)
    }

    /// Parses a TOML declaration; `origin` names it in errors. A syntax
    /// error gives the line and column, not the text there.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self> {
        let value: Value = toml::from_str(text).map_err(|e| {
            let at = e.span().map_or_else(String::new, |span| {
                let before = &text.as_bytes()[..span.start.min(text.len())];
                let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
                let column = before.iter().rev().take_while(|&&b| b != b'\n').count() + 1;
                format!("line {line}, column {column}: ")
            });
            EffectsError::Syntax {
                origin: origin.to_string(),
                message: format!("{at}{}", quote_message(e.message())),
            }
        })?;
        Self::from_json(&value, origin)
    }

    /// The `"sao_effects"` object of a glTF file's default-scene extras (else
    /// the first scene's, else the asset's); `Ok(None)` when it has none.
    /// The file (the scene the caller named) is opened once, without
    /// blocking, must be a regular file, and only its JSON is read (a GLB's
    /// JSON chunk, at most the loader's default byte cap).
    pub fn from_gltf_file(path: &Path) -> Result<Option<Self>> {
        let read = |source| EffectsError::Read {
            path: path.to_path_buf(),
            source,
        };
        let opened = fsopen::open_regular(path, Links::Follow).map_err(read)?;
        let cap = crate::LoadLimits::default().max_bytes;
        let size = opened.meta.len();
        let mut file = opened.file;
        use std::io::Read;
        let mut head = Vec::with_capacity(20);
        (&mut file).take(20).read_to_end(&mut head).map_err(read)?;
        let rest = if crate::glb::is_glb(&head) && head.len() == 20 {
            // Header (12 bytes) and the first chunk's header: read just its data.
            u64::from(u32::from_le_bytes([head[12], head[13], head[14], head[15]]))
        } else {
            size.saturating_sub(head.len() as u64)
        };
        if rest > cap {
            return Err(EffectsError::TooLarge {
                path: path.to_path_buf(),
                bytes: rest,
                limit: cap,
            });
        }
        let mut bytes = head;
        file.take(rest).read_to_end(&mut bytes).map_err(read)?;
        Self::from_gltf_slice(&bytes, &path.display().to_string())
    }

    /// [`Self::from_gltf_file`] on bytes already read (.gltf JSON or .glb;
    /// a GLB may end after its JSON chunk). Only the JSON is parsed (as
    /// JSON, not by the gltf crate: no glTF validation, and nothing that
    /// can panic).
    pub fn from_gltf_slice(bytes: &[u8], origin: &str) -> Result<Option<Self>> {
        let syntax = |message: String| EffectsError::Syntax {
            origin: origin.to_string(),
            message,
        };
        let json = if crate::glb::is_glb(bytes) {
            crate::glb::json_chunk(bytes).map_err(|e| syntax(format!("malformed GLB: {e}")))?
        } else {
            bytes
        };
        let root: Value = serde_json::from_slice(json).map_err(|e| {
            syntax(format!(
                "line {}, column {}: not glTF JSON ({:?})",
                e.line(),
                e.column(),
                e.classify()
            ))
        })?;
        let scenes = root.get("scenes").and_then(Value::as_array);
        let scene = scenes.and_then(|all| {
            root.get("scene")
                .and_then(Value::as_u64)
                .and_then(|i| all.get(usize::try_from(i).ok()?))
                .or(all.first())
        });
        let candidates = [
            scene.and_then(|s| s.get("extras")),
            root.get("asset").and_then(|a| a.get("extras")),
        ];
        for extras in candidates.into_iter().flatten() {
            if let Some(decl) = extras.get(EXTRAS_KEY) {
                return Self::from_json(decl, origin).map(Some);
            }
        }
        Ok(None)
    }

    /// Validates a declaration already parsed into JSON values (the schema of
    /// the module docs).
    pub fn from_json(value: &Value, origin: &str) -> Result<Self> {
        let top = value.as_object().ok_or_else(|| EffectsError::BadValue {
            origin: origin.to_string(),
            effect: "sao_effects",
            field: "",
            value: quote(&value.to_string()),
            valid: "a table of effects",
        })?;
        let mut effects = Self::none();
        for (key, v) in top {
            match key.as_str() {
                "ao" => effects.ao = Some(parse_ao(v, origin)?),
                "environment" => effects.environment = Some(parse_environment(v, origin)?),
                "none" => {
                    if v != &Value::Bool(true) || top.len() != 1 {
                        return Err(EffectsError::BadValue {
                            origin: origin.to_string(),
                            effect: "none",
                            field: "",
                            value: quote(&v.to_string()),
                            valid: "`true`, and the only key",
                        });
                    }
                }
                other => {
                    return Err(EffectsError::UnknownEffect {
                        origin: origin.to_string(),
                        effect: quote(other),
                    });
                }
            }
        }
        Ok(effects)
    }

    /// These effects with `o`'s changes applied. Turning AO on without a
    /// radius uses `fallback_radius`; environment on without a name uses
    /// [`Environment::Sky`].
    pub fn with(mut self, o: &EffectsOverride, fallback_radius: f32) -> Self {
        if o.none {
            self = Self::none();
        }
        match o.ao {
            Some(false) => self.ao = None,
            Some(true) if self.ao.is_none() => {
                self.ao = Some(AoEffect {
                    radius: fallback_radius,
                    bent_normals: false,
                })
            }
            _ => {}
        }
        if let Some(ao) = &mut self.ao {
            if let Some(r) = o.radius {
                ao.radius = r;
            }
            if let Some(b) = o.bent_normals {
                ao.bent_normals = b;
            }
        }
        match o.environment {
            Some(None) => self.environment = None,
            Some(Some(env)) => {
                let intensity = self.environment.map_or(1.0, |e| e.intensity);
                self.environment = Some(EnvironmentEffect {
                    environment: env,
                    intensity,
                });
            }
            None => {}
        }
        self
    }
}

/// Changes to a scene's declared effects (from the user). `None` fields keep
/// what the scene declares.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct EffectsOverride {
    /// Drop every declared effect first (`none`).
    pub none: bool,
    /// AO on or off.
    pub ao: Option<bool>,
    /// AO radius, world units.
    pub radius: Option<f32>,
    /// Bent normals on or off (only with AO).
    pub bent_normals: Option<bool>,
    /// `Some(None)`: environment lighting off; `Some(Some(e))`: on with `e`.
    pub environment: Option<Option<Environment>>,
}

impl EffectsOverride {
    /// Parses a comma-separated list such as `ao=on,radius=0.5,bent=off,env=studio`
    /// (`env=off` turns environment lighting off; `none` drops the scene's
    /// effects first). Errors name the key and give `origin` (e.g. `--effects`).
    pub fn parse(text: &str, origin: &str) -> Result<Self> {
        let mut o = Self::default();
        for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let (key, value) = item.split_once('=').unwrap_or((item, ""));
            let bad = |effect, field, valid| EffectsError::BadValue {
                origin: origin.to_string(),
                effect,
                field,
                value: value.to_string(),
                valid,
            };
            let switch = |effect, field| match value {
                "on" | "true" => Ok(true),
                "off" | "false" => Ok(false),
                _ => Err(bad(effect, field, "on or off")),
            };
            match key {
                "none" if value.is_empty() => o.none = true,
                "ao" => o.ao = Some(switch("ao", "")?),
                "bent" | "bent_normals" => o.bent_normals = Some(switch("ao", "bent_normals")?),
                "radius" => {
                    let r = value
                        .parse::<f32>()
                        .ok()
                        .filter(|r| r.is_finite() && *r > 0.0);
                    o.radius = Some(r.ok_or_else(|| bad("ao", "radius", RADIUS_VALID))?);
                }
                "env" | "environment" => {
                    o.environment = Some(match value {
                        "off" | "none" => None,
                        name => Some(Environment::from_name(name).ok_or_else(|| {
                            EffectsError::UnknownEnvironment {
                                origin: origin.to_string(),
                                name: name.to_string(),
                            }
                        })?),
                    })
                }
                other => {
                    return Err(EffectsError::UnknownEffect {
                        origin: origin.to_string(),
                        effect: other.to_string(),
                    });
                }
            }
        }
        Ok(o)
    }
}

const EXTRAS_KEY: &str = "sao_effects";

/// A parser's message, cut to a line (toml's messages may carry the value
/// they choke on).
fn quote_message(m: &str) -> String {
    let first = m.lines().next().unwrap_or("");
    let mut out: String = first.chars().take(120).collect();
    if first.chars().nth(120).is_some() {
        out.push('…');
    }
    out
}

/// Reads at most `cap` bytes of an opened file, refusing a larger one (by
/// its `fstat` size, and again by what was read, for a file that grows).
fn read_capped(path: &Path, opened: fsopen::Opened, cap: u64) -> Result<Vec<u8>> {
    let bytes = opened.meta.len();
    let too_large = |bytes| EffectsError::TooLarge {
        path: path.to_path_buf(),
        bytes,
        limit: cap,
    };
    if bytes > cap {
        return Err(too_large(bytes));
    }
    let data = fsopen::read_at_most(opened, cap + 1).map_err(|source| EffectsError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    if data.len() as u64 > cap {
        return Err(too_large(data.len() as u64));
    }
    Ok(data)
}
const RADIUS_VALID: &str = "a finite number > 0 (world units)";
const INTENSITY_VALID: &str = "a finite number in 0..=100";

fn check_range(
    origin: &str,
    effect: &'static str,
    field: &'static str,
    v: f32,
    valid: &'static str,
    ok: impl Fn(f32) -> bool,
) -> Result<()> {
    if v.is_finite() && ok(v) {
        Ok(())
    } else {
        Err(EffectsError::BadValue {
            origin: origin.to_string(),
            effect,
            field,
            value: v.to_string(),
            valid,
        })
    }
}

/// The fields of one effect's table, with unknown fields rejected.
fn table<'a>(
    v: &'a Value,
    origin: &str,
    effect: &'static str,
    fields: &[&str],
) -> Result<&'a Map<String, Value>> {
    let t = v.as_object().ok_or_else(|| EffectsError::BadValue {
        origin: origin.to_string(),
        effect,
        field: "",
        value: quote(&v.to_string()),
        valid: "a table of fields",
    })?;
    if let Some(unknown) = t.keys().find(|k| !fields.contains(&k.as_str())) {
        return Err(EffectsError::UnknownField {
            origin: origin.to_string(),
            effect,
            field: quote(unknown),
        });
    }
    Ok(t)
}

/// A numeric field (f64 in the file, f32 here; values that do not fit are out of range).
fn number(
    t: &Map<String, Value>,
    origin: &str,
    effect: &'static str,
    field: &'static str,
    valid: &'static str,
    ok: impl Fn(f32) -> bool,
) -> Result<Option<f32>> {
    let Some(v) = t.get(field) else {
        return Ok(None);
    };
    let bad = || EffectsError::BadValue {
        origin: origin.to_string(),
        effect,
        field,
        value: quote(&v.to_string()),
        valid,
    };
    let x = v.as_f64().ok_or_else(bad)? as f32;
    check_range(origin, effect, field, x, valid, ok)?;
    Ok(Some(x))
}

fn parse_ao(v: &Value, origin: &str) -> Result<AoEffect> {
    let t = table(v, origin, "ao", &["radius", "bent_normals"])?;
    let radius =
        number(t, origin, "ao", "radius", RADIUS_VALID, |r| r > 0.0)?.ok_or_else(|| {
            EffectsError::BadValue {
                origin: origin.to_string(),
                effect: "ao",
                field: "radius",
                value: "(missing)".into(),
                valid: RADIUS_VALID,
            }
        })?;
    let bent_normals = match t.get("bent_normals") {
        None => false,
        Some(Value::Bool(b)) => *b,
        Some(other) => {
            return Err(EffectsError::BadValue {
                origin: origin.to_string(),
                effect: "ao",
                field: "bent_normals",
                value: quote(&other.to_string()),
                valid: "true or false",
            });
        }
    };
    Ok(AoEffect {
        radius,
        bent_normals,
    })
}

fn parse_environment(v: &Value, origin: &str) -> Result<EnvironmentEffect> {
    let t = table(v, origin, "environment", &["name", "intensity"])?;
    let environment = match t.get("name") {
        Some(Value::String(name)) => {
            Environment::from_name(name).ok_or_else(|| EffectsError::UnknownEnvironment {
                origin: origin.to_string(),
                name: quote(name),
            })?
        }
        other => {
            return Err(EffectsError::BadValue {
                origin: origin.to_string(),
                effect: "environment",
                field: "name",
                value: other.map_or("(missing)".into(), |v| quote(&v.to_string())),
                valid: "a string naming an environment (sky, studio)",
            });
        }
    };
    let intensity = number(
        t,
        origin,
        "environment",
        "intensity",
        INTENSITY_VALID,
        |i| (0.0..=100.0).contains(&i),
    )?
    .unwrap_or(1.0);
    Ok(EnvironmentEffect {
        environment,
        intensity,
    })
}

/// Whether `path` names a glTF file (`.gltf` / `.glb`) rather than a folder
/// or another mesh format.
fn is_gltf(path: &Path) -> bool {
    !path.is_dir()
        && path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"))
}
