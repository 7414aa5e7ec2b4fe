//! STL, OBJ and PLY files and folders of them: each format read (binary and
//! ASCII), colours, the folder as one scene of one object per file, the
//! caps, confinement (links, `mtllib` outside the folder), bad files as
//! typed errors, and every STL, OBJ and PLY file of Debian's
//! `assimp-testmodels` loading or failing with a typed error.

use sao_scene::{LoadLimits, SceneError, load_mesh_file, load_mesh_folder, load_scene};
use std::path::{Path, PathBuf};

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sao-scene-meshes-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const TETRA: [[f32; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
];
const FACES: [[usize; 3]; 4] = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];

fn binary_stl(faces: &[[usize; 3]], declared: u32) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend(declared.to_le_bytes());
    for f in faces {
        b.extend([0u8; 12]); // normal
        for &i in f {
            for c in TETRA[i] {
                b.extend(c.to_le_bytes());
            }
        }
        b.extend([0u8; 2]);
    }
    b
}

fn ascii_stl(x0: &str) -> String {
    let mut s = String::from("solid tetra\n");
    for f in FACES {
        s += "facet normal 0 0 0\nouter loop\n";
        for i in f {
            let [x, y, z] = TETRA[i];
            let x = if i == 1 {
                x0.to_string()
            } else {
                x.to_string()
            };
            s += &format!("vertex {x} {y} {z}\n");
        }
        s += "endloop\nendfacet\n";
    }
    s + "endsolid tetra\n"
}

const OBJ: &str = "mtllib colours.mtl\nv 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nv 0 0 1 1 1 1\nusemtl red\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
const MTL: &str = "newmtl red\nKd 0.9 0.1 0.05\n";

fn ascii_ply(extra_face: &str) -> String {
    format!(
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n0 0 0 255 0 0\n1 0 0 255 0 0\n0 1 0 255 0 0\n0 0 1 255 0 0\n3 0 2 1\n4 0 1 3 2\n{extra_face}",
        if extra_face.is_empty() { 2 } else { 3 }
    )
}

fn binary_ply() -> Vec<u8> {
    let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 4\nproperty list uchar uint vertex_indices\nend_header\n".to_vec();
    for v in TETRA {
        for c in v {
            b.extend(c.to_le_bytes());
        }
    }
    for f in FACES {
        b.push(3);
        for i in f {
            b.extend((i as u32).to_le_bytes());
        }
    }
    b
}

fn write(dir: &Path, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn stl_obj_and_ply_files_load_with_their_colours() {
    let d = temp_dir("formats");
    for (name, bytes) in [
        ("binary.stl", binary_stl(&FACES, 4)),
        ("ascii.stl", ascii_stl("1").into_bytes()),
        ("binary.ply", binary_ply()),
    ] {
        let s = load_scene(write(&d, name, bytes)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(s.objects.len(), 1, "{name}");
        assert_eq!(s.triangle_count(), 4, "{name}");
        assert_eq!(s.objects[0].name, name.split('.').next().unwrap());
        assert_eq!(s.objects[0].normals.len(), s.objects[0].positions.len());
        assert!(s.ao_radius > 0.0);
    }
    // OBJ: the material's diffuse colour and the vertex colours.
    write(&d, "colours.mtl", MTL);
    let s = load_scene(write(&d, "tetra.obj", OBJ)).expect("obj");
    assert_eq!(s.triangle_count(), 4);
    let o = &s.objects[0];
    assert_eq!(o.color.map(|c| c[0]), Some(0.9), "Kd from the mtllib");
    assert_eq!(o.colors.len(), o.positions.len(), "vertex colours kept");
    // PLY: vertex colours (uchar / 255) and a quad as two triangles.
    let s = load_scene(write(&d, "ply.ply", ascii_ply(""))).expect("ply");
    assert_eq!(s.triangle_count(), 3);
    assert_eq!(s.objects[0].colors[0], [1.0, 0.0, 0.0, 1.0]);
}

#[test]
fn a_folder_of_mesh_files_is_one_scene_of_one_object_per_file() {
    let d = temp_dir("folder");
    write(&d, "b_kidney.stl", binary_stl(&FACES, 4));
    write(&d, "a_liver.ply", ascii_ply(""));
    write(&d, "c_heartFBXASC032wall.obj", OBJ);
    write(&d, "colours.mtl", MTL);
    write(&d, "notes.txt", "not a mesh");
    let s = load_scene(&d).expect("folder");
    let names: Vec<&str> = s.objects.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(
        names,
        ["a_liver", "b_kidney", "c_heart wall"],
        "file order, readable names"
    );
    assert_eq!(s.triangle_count(), 3 + 4 + 4);
    assert!(s.objects.iter().all(|o| o.parent.is_none()));
    // The caps count the whole folder.
    let tight = LoadLimits {
        max_vertices: 10,
        ..LoadLimits::default()
    };
    match load_mesh_folder(&d, &tight) {
        Err(SceneError::TooLarge {
            what: "vertices", ..
        }) => {}
        other => panic!("expected TooLarge vertices, got {other:?}"),
    }
    let tight = LoadLimits {
        max_bytes: 600,
        ..LoadLimits::default()
    };
    match load_mesh_folder(&d, &tight) {
        Err(SceneError::TooLarge {
            what: "file bytes", ..
        }) => {}
        other => panic!("expected TooLarge file bytes, got {other:?}"),
    }
    // A link inside the folder is refused, not followed.
    #[cfg(unix)]
    {
        let outside = temp_dir("folder-outside");
        let target = write(&outside, "secret.stl", binary_stl(&FACES, 4));
        std::os::unix::fs::symlink(&target, d.join("d_link.stl")).unwrap();
        match load_scene(&d) {
            Err(e @ SceneError::Refused { .. }) => assert!(e.to_string().contains("link"), "{e}"),
            other => panic!("expected Refused, got {other:?}"),
        }
    }
    // A folder with no mesh file has no geometry.
    let empty = temp_dir("folder-empty");
    write(&empty, "readme.txt", "x");
    assert!(matches!(
        load_scene(&empty),
        Err(SceneError::NoGeometry { .. })
    ));
}

#[test]
fn an_mtllib_outside_the_folder_is_not_read() {
    let d = temp_dir("mtl-outside");
    let inner = d.join("inner");
    std::fs::create_dir_all(&inner).unwrap();
    write(&d, "colours.mtl", MTL);
    let obj = OBJ.replace("mtllib colours.mtl", "mtllib ../colours.mtl");
    let s = load_scene(write(&inner, "t.obj", obj)).expect("loads without its materials");
    assert_eq!(
        s.objects[0].color, None,
        "the material outside was not read"
    );
    let abs = OBJ.replace(
        "mtllib colours.mtl",
        &format!("mtllib {}", d.join("colours.mtl").display()),
    );
    let s = load_scene(write(&inner, "abs.obj", abs)).expect("loads");
    assert_eq!(s.objects[0].color, None, "an absolute mtllib was not read");
}

#[test]
fn bad_mesh_files_are_typed_errors() {
    let d = temp_dir("bad");
    let bad_file = |name: &str, bytes: &[u8]| match load_scene(write(&d, name, bytes)) {
        Err(e @ SceneError::BadMeshFile { .. }) => e.to_string(),
        other => panic!("{name}: expected BadMeshFile, got {other:?}"),
    };
    // A binary STL declaring 1,000,000 triangles with one present.
    let e = bad_file("short.stl", &binary_stl(&FACES[..1], 1_000_000));
    assert!(e.contains("STL"), "{e}");
    bad_file("garbage.ply", b"ply\nformat nonsense\n\x00\x01");
    bad_file("noheader.ply", b"not a ply at all");
    bad_file("range.ply", ascii_ply("3 0 1 9\n").as_bytes());
    bad_file("range.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
    bad_file("truncated.ply", &binary_ply()[..200]);
    // A NaN vertex: stl_io refuses it itself, the loader for the others.
    bad_file("nan.stl", ascii_stl("nan").as_bytes());
    match load_scene(write(
        &d,
        "nan.obj",
        "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )) {
        Err(SceneError::BadMesh { .. }) => {}
        other => panic!("expected BadMesh, got {other:?}"),
    }
    // No triangles.
    match load_scene(write(&d, "empty.stl", binary_stl(&[], 0))) {
        Err(SceneError::NoGeometry { .. }) => {}
        other => panic!("expected NoGeometry, got {other:?}"),
    }
    // A file over the byte cap is refused before it is read.
    let tight = LoadLimits {
        max_bytes: 100,
        ..LoadLimits::default()
    };
    match load_mesh_file(write(&d, "big.stl", binary_stl(&FACES, 4)), &tight) {
        Err(SceneError::TooLarge {
            what: "file bytes", ..
        }) => {}
        other => panic!("expected TooLarge, got {other:?}"),
    }
    assert!(matches!(
        load_scene(d.join("missing.stl")),
        Err(SceneError::Io { .. })
    ));
    assert!(matches!(
        load_scene(write(&d, "x.fbx", b"x")),
        Err(SceneError::UnknownFormat { .. })
    ));
    // A FIFO named .stl never blocks the load.
    #[cfg(unix)]
    {
        let fifo = d.join("fifo.stl");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: a valid NUL-terminated path.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        assert!(matches!(load_scene(&fifo), Err(SceneError::Io { .. })));
    }
}

#[test]
fn every_stl_obj_and_ply_of_assimp_testmodels_loads_or_is_a_typed_error() {
    let root = Path::new("/usr/share/assimp/models");
    assert!(
        root.is_dir(),
        "assimp-testmodels missing (apt-get install assimp-testmodels)"
    );
    let mut loaded = Vec::new();
    let mut failed = Vec::new();
    for dir in ["STL", "OBJ", "PLY"] {
        let mut files: Vec<PathBuf> = std::fs::read_dir(root.join(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| sao_scene::MeshFormat::of(p).is_some() && p.is_file())
            .collect();
        files.sort();
        for f in files {
            let name = f.strip_prefix(root).unwrap().display().to_string();
            match load_scene(&f) {
                Ok(s) => loaded.push(format!("{name}: {} triangles", s.triangle_count())),
                Err(e) => failed.push(format!("{name}: {e}")),
            }
        }
    }
    eprintln!(
        "loaded:\n  {}\nfailed:\n  {}",
        loaded.join("\n  "),
        failed.join("\n  ")
    );
    // The well-formed classics load.
    for must in [
        "STL/Spider_ascii.stl",
        "STL/Spider_binary.stl",
        "STL/triangle.stl",
        "OBJ/box.obj",
        "OBJ/spider.obj",
        "PLY/cube.ply",
        "PLY/cube_binary.ply",
    ] {
        assert!(
            loaded.iter().any(|l| l.starts_with(&format!("{must}:"))),
            "{must} did not load: {failed:?}"
        );
    }
}
