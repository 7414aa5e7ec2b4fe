//! Every glTF 2.0 file of Debian's `assimp-testmodels` (the glTF sample and
//! conformance models plus deliberately broken ones) against the outcome
//! written here: it loads, with a geometry check (triangle count, finite
//! bounds, indices in range), or it is refused with the named typed error.
//! No file may panic or take longer than the time bound. The package is
//! required: without it this test fails and says how to install it.

use sao_scene::{SceneError, load_gltf};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Where the package puts its glTF 2.0 models (`dpkg -L assimp-testmodels`).
const DEFAULT_ROOT: &str = "/usr/share/assimp/models/glTF2";
/// The most one file may take (debug build, two shared cores).
const TIME_BOUND: Duration = Duration::from_secs(30);

/// The expected outcome of one file.
#[derive(Clone, Copy, Debug)]
enum Want {
    /// Loads with exactly this many triangles.
    Loads(usize),
    /// Refused with this [`SceneError`] variant.
    Refused(&'static str),
}
use Want::{Loads, Refused};

/// Every file, relative to [`DEFAULT_ROOT`], and what it must give.
const EXPECTED: &[(&str, Want)] = &[
    (
        "2CylinderEngine-glTF-Binary/2CylinderEngine.glb",
        Loads(121_496),
    ),
    ("BoxBadNormals-glTF-Binary/BoxBadNormals.glb", Loads(12)),
    ("BoxTexcoords-glTF/boxTexcoords.gltf", Loads(12)),
    ("BoxTextured-glTF/BoxTextured.gltf", Loads(12)),
    ("BoxTextured-glTF-Binary/BoxTextured.glb", Loads(12)),
    ("BoxTextured-glTF-Embedded/BoxTextured.gltf", Loads(12)),
    (
        "BoxTextured-glTF-pbrSpecularGlossiness/BoxTextured.gltf",
        Loads(12),
    ),
    (
        "BoxTextured-glTF-techniqueWebGL/BoxTextured.gltf",
        Loads(12),
    ),
    // Infinite positions, and POSITION accessors without min/max (which
    // gltf-json's validation requires, as the specification does).
    (
        "BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb",
        Refused("Gltf"),
    ),
    ("ClearCoat-glTF/ClearCoatTest.gltf", Loads(37_116)),
    // Truncated (35-vertex) POSITION accessors, without min/max.
    ("IncorrectVertexArrays/Cube.gltf", Refused("Gltf")),
    (
        "IndexOutOfRange/AllIndicesOutOfRange.gltf",
        Refused("IndexOutOfRange"),
    ),
    (
        "IndexOutOfRange/IndexOutOfRange.gltf",
        Refused("IndexOutOfRange"),
    ),
    // Its buffer's .bin file is not in the folder.
    ("MissingBin/BoxTextured.gltf", Refused("Uri")),
    (
        "RecursiveNodes/RecursiveNodes.gltf",
        Refused("BadHierarchy"),
    ),
    ("SchemaFailures/sceneWrongType.gltf", Refused("Gltf")),
    // `"scene": 0` with no scenes (an index out of bounds), and a scene
    // without `nodes` (optional in the specification; gltf-json requires it).
    ("TestNoRootNode/NoScene.gltf", Refused("Gltf")),
    ("TestNoRootNode/SceneWithoutNodes.gltf", Refused("Gltf")),
    ("cameras/Cameras.gltf", Loads(2)),
    (
        "draco/2CylinderEngine.gltf",
        Refused("UnsupportedExtension"),
    ),
    // Modes 0-3 and 7-10: points and lines (no surface, left out); 4-6
    // and 11-15: a quad as a strip, a fan or a list, indexed or not.
    (
        "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_00.gltf",
        Refused("NoGeometry"),
    ),
    (
        "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_01.gltf",
        Refused("NoGeometry"),
    ),
    (
        "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_02.gltf",
        Refused("NoGeometry"),
    ),
    (
        "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_03.gltf",
        Refused("NoGeometry"),
    ),
    (
        "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_04.gltf",
        Loads(2),
    ),
    (
        "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_05.gltf",
        Loads(2),
    ),
    (
        "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_06.gltf",
        Loads(2),
    ),
    (
        "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_07.gltf",
        Refused("NoGeometry"),
    ),
    (
        "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_08.gltf",
        Refused("NoGeometry"),
    ),
    (
        "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_09.gltf",
        Refused("NoGeometry"),
    ),
    (
        "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_10.gltf",
        Refused("NoGeometry"),
    ),
    (
        "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_11.gltf",
        Loads(2),
    ),
    (
        "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_12.gltf",
        Loads(2),
    ),
    (
        "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_13.gltf",
        Loads(2),
    ),
    (
        "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_14.gltf",
        Loads(2),
    ),
    (
        "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_15.gltf",
        Loads(2),
    ),
    (
        "glTF-Sample-Models/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf",
        Loads(12),
    ),
    ("issue_3269/texcoord_crash.gltf", Loads(10)),
    ("simple_skin/simple_skin.gltf", Loads(8)),
    ("textureTransform/TextureTransformTest.gltf", Loads(24)),
    ("wrongTypes/badArray.gltf", Refused("Gltf")),
    // A malformed material extension: geometry is unaffected.
    ("wrongTypes/badExtension.gltf", Loads(12)),
    ("wrongTypes/badNumber.gltf", Refused("Gltf")),
    ("wrongTypes/badObject.gltf", Refused("Gltf")),
    ("wrongTypes/badString.gltf", Refused("Gltf")),
    ("wrongTypes/badUint.gltf", Refused("Gltf")),
];

fn variant(e: &SceneError) -> &'static str {
    match e {
        SceneError::Gltf { .. } => "Gltf",
        SceneError::ParserPanic { .. } => "ParserPanic",
        SceneError::NoGeometry { .. } => "NoGeometry",
        SceneError::BadMesh { .. } => "BadMesh",
        SceneError::BadHierarchy { .. } => "BadHierarchy",
        SceneError::Uri { .. } => "Uri",
        SceneError::TooLarge { .. } => "TooLarge",
        SceneError::BadGlb { .. } => "BadGlb",
        SceneError::BadBuffer { .. } => "BadBuffer",
        SceneError::BadAccessor { .. } => "BadAccessor",
        SceneError::IndexOutOfRange { .. } => "IndexOutOfRange",
        SceneError::UndeclaredExtension { .. } => "UndeclaredExtension",
        SceneError::UnsupportedExtension { .. } => "UnsupportedExtension",
        _ => "other",
    }
}

fn gltf_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            gltf_files(&p, out);
        } else if p
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"))
        {
            out.push(p);
        }
    }
}

/// What one file gave: Ok(triangles) after the geometry checks, or the error.
fn outcome(path: PathBuf) -> Result<Result<usize, (String, String)>, String> {
    let (tx, rx) = std::sync::mpsc::channel();
    let worker = std::thread::spawn(move || {
        let r = load_gltf(&path).map(|scene| {
            for o in &scene.objects {
                assert_eq!(o.normals.len(), o.positions.len(), "{}", o.name);
                assert!(o.indices.iter().all(|&i| (i as usize) < o.positions.len()));
                assert!(o.positions.iter().all(|p| p.is_finite()));
            }
            let (lo, hi) = scene.bounds().expect("a loaded scene has vertices");
            assert!(lo.is_finite() && hi.is_finite() && lo.cmple(hi).all());
            assert!(scene.ao_radius.is_finite() && scene.ao_radius > 0.0);
            // The triangles cover some area (not a soup of degenerate ones).
            let area: f32 = scene
                .objects
                .iter()
                .flat_map(|o| {
                    o.indices.chunks_exact(3).map(|t| {
                        let [a, b, c] = [t[0], t[1], t[2]].map(|i| o.positions[i as usize]);
                        (b - a).cross(c - a).length() * 0.5
                    })
                })
                .sum();
            assert!(area > 0.0 && area.is_finite(), "area {area}");
            scene.triangle_count()
        });
        let _ = tx.send(r.map_err(|e| (variant(&e).to_string(), e.to_string())));
    });
    match rx.recv_timeout(TIME_BOUND) {
        Ok(r) => {
            worker.join().map_err(|_| "panicked".to_string())?;
            Ok(r)
        }
        Err(std::sync::mpsc::RecvTimeoutError::Timeout) => Err(format!("over {TIME_BOUND:?}")),
        Err(_) => Err("panicked".into()),
    }
}

#[test]
fn every_gltf2_file_of_assimp_testmodels_gives_its_expected_outcome() {
    let root = std::env::var_os("SAO_ASSIMP_MODELS")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(DEFAULT_ROOT));
    assert!(
        root.is_dir(),
        "{} not found: install the corpus with `apt-get install -y assimp-testmodels` \
         (or set SAO_ASSIMP_MODELS to its glTF2 folder)",
        root.display()
    );
    let mut files = Vec::new();
    gltf_files(&root, &mut files);
    let mut failures = Vec::new();
    let (mut loaded, mut refused) = (0, std::collections::BTreeMap::<String, usize>::new());
    for file in &files {
        let rel = file
            .strip_prefix(&root)
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let started = Instant::now();
        let got = outcome(file.clone());
        let took = started.elapsed();
        let want = EXPECTED.iter().find(|(p, _)| *p == rel).map(|(_, w)| *w);
        println!("{rel}: {got:?} in {took:.2?}");
        match (&got, want) {
            (Err(problem), _) => failures.push(format!("{rel}: {problem}")),
            (_, None) => failures.push(format!("{rel}: not in EXPECTED (gave {got:?})")),
            (Ok(Ok(n)), Some(Loads(want))) if *n == want => loaded += 1,
            (Ok(Err((v, _))), Some(Refused(want))) if v == want => {
                *refused.entry(v.clone()).or_default() += 1
            }
            (Ok(r), Some(w)) => failures.push(format!("{rel}: expected {w:?}, got {r:?}")),
        }
    }
    for (rel, _) in EXPECTED {
        if !files
            .iter()
            .any(|f| f.strip_prefix(&root).unwrap() == Path::new(rel))
        {
            failures.push(format!("{rel}: listed but not in the corpus"));
        }
    }
    println!("{} files: {loaded} load, refused: {refused:?}", files.len());
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
