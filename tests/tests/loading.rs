//! Loading as a pipeline: each node is built once per load and each file read
//! once, and a relative path means the same after `--set` wherever the graph
//! file lives (the working directory) as inside the file (the file's directory).

use std::path::{Path, PathBuf};

use phonate_core::circuit::Circuit;
use phonate_core::{Graph, LoadOptions};
use phonate_tests::{cli, graph_path, load_graph, repo_root, scratch};

#[test]
fn when_loading_and_building_two_mass_a_expect_one_build_per_node_and_one_read_per_file() {
    let g = load_graph("two_mass_a.ron", &[]);
    let _circuit = Circuit::build(&g).unwrap();
    let s = g.stats();
    let builds: Vec<(&str, usize)> = s.builds.iter().map(|(n, b)| (n.as_str(), *b)).collect();
    assert_eq!(builds, [("lungs", 1), ("trachea", 1), ("glottis", 1), ("tract", 1), ("lips", 1)]);
    let names: Vec<String> = s.files.iter().map(|f| f.path.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(names, ["letalker_trachea_32sections.csv", "story1996_letalker_44sections.csv"]);
    for f in &s.files {
        assert_eq!(f.reads, 1, "{}", f.path.display());
        // Asked for by the tube's build and by its neighbours' adjacency query.
        assert!(f.requests >= 2, "{}: {} requests", f.path.display(), f.requests);
    }
}

#[test]
fn when_a_second_circuit_is_built_expect_one_more_build_and_no_file_read() {
    let g = load_graph("two_mass_a.ron", &[]);
    Circuit::build(&g).unwrap();
    Circuit::build(&g).unwrap();
    let s = g.stats();
    assert!(s.builds.iter().all(|(_, b)| *b == 2), "{:?}", s.builds);
    assert!(s.files.iter().all(|f| f.reads == 1), "{:?}", s.files);
}

fn load_with_set(value: &str, set_base_dir: Option<PathBuf>) -> Result<Graph, String> {
    phonate_nodes::link();
    let opts = LoadOptions { sets: vec![("tract.areas_file".into(), value.into())], set_base_dir, ..Default::default() };
    Graph::load(&graph_path("vowel_a_tract.ron"), &opts).map_err(|e| e.to_string())
}

#[test]
fn when_set_path_is_relative_expect_set_base_dir_else_graph_dir() {
    let root = repo_root();
    // The CLI's case: relative to the directory given (the working directory).
    let g = load_with_set("\"data/story1996_letalker_44sections.csv#ii\"", Some(root.clone())).unwrap();
    assert_eq!(g.nodes[g.node_index("tract").unwrap()].set_fields, ["areas_file"]);
    assert_eq!(g.stats().files[0].path, root.join("data/story1996_letalker_44sections.csv"));
    // No directory given: as if written in the file, against graphs/.
    let g = load_with_set("\"../data/story1996_letalker_44sections.csv#ii\"", None).unwrap();
    assert_eq!(g.stats().files[0].path, root.join("graphs/../data/story1996_letalker_44sections.csv"));
    // The message names the path as resolved.
    let err = load_with_set("\"../data/story1996_letalker_44sections.csv#ii\"", Some(root.clone())).unwrap_err();
    let resolved = root.join("../data/story1996_letalker_44sections.csv");
    assert!(err.contains("field `areas_file`") && err.contains(&format!("cannot read {}", resolved.display())), "{err}");
}

/// `path` written relative to the working directory.
fn relative_to_cwd(path: &Path) -> String {
    let root = repo_root();
    let cwd = std::env::current_dir().unwrap();
    let below = cwd.strip_prefix(&root).expect("tests run inside the repository");
    let up = "../".repeat(below.components().count());
    format!("{up}{}", path.strip_prefix(&root).unwrap().display())
}

#[test]
fn when_cli_set_path_is_relative_expect_working_directory_not_graph_directory() {
    // The graph lives one level deeper than the working directory, so the two
    // readings of the relative path name different files; only one exists.
    let dir = scratch("loading_set_cwd");
    std::fs::create_dir_all(dir.join("graph")).unwrap();
    let text = std::fs::read_to_string(graph_path("vowel_a_tract.ron")).unwrap().replace("../data/story1996_letalker_44sections.csv#aa", "v.csv");
    std::fs::write(dir.join("graph/g.ron"), text).unwrap();
    std::fs::write(dir.join("graph/v.csv"), "length_cm,area_cm2\n8.0,2.0\n9.0,5.0\n").unwrap();
    std::fs::write(dir.join("v.csv"), "length_cm,area_cm2\n8.0,1.0\n9.0,7.0\n").unwrap();
    let set = format!("tract.areas_file=\"{}\"", relative_to_cwd(&dir.join("v.csv")));
    let out = dir.join("out");
    let (code, _, err) = cli(&["run", dir.join("graph/g.ron").to_str().unwrap(), "--out", out.to_str().unwrap(), "--duration-s", "0.01", "--set", &set]);
    assert_eq!(code, 0, "{err}");
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    // The working directory's table (last area 7), not graph/v.csv (last area 5).
    assert_eq!(s["nodes"]["lips"]["area_cm2"], 7);
    // Inside the file, the same name is the graph directory's table.
    let (code, _, err) = cli(&["run", dir.join("graph/g.ron").to_str().unwrap(), "--out", out.to_str().unwrap(), "--duration-s", "0.01"]);
    assert_eq!(code, 0, "{err}");
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["nodes"]["lips"]["area_cm2"], 5);
}
