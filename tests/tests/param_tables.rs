//! Every registered kind's parameter table matches its struct: no field
//! without a row, no row without a field, numeric defaults as the table says
//! (`phonate_core::params::table_mismatches`, which works from the example, so
//! a kind with a hand-written table is held to the same rule).

#[test]
fn when_every_kind_serialized_expect_its_fields_equal_to_its_table() {
    phonate_nodes::link();
    let kinds = phonate_core::params::registered();
    assert!(kinds.len() >= 16, "only {} kinds registered", kinds.len());
    let mut problems = Vec::new();
    for info in &kinds {
        match phonate_core::params::table_mismatches(info) {
            Ok(p) => problems.extend(p),
            Err(e) => problems.push(e),
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn when_a_table_row_is_missing_expect_the_field_named() {
    // The check itself: drop one row of a real kind's table and it must say which.
    let mut info = phonate_core::params::lookup("two_mass").expect("registered");
    let rows: Vec<_> = info.params.iter().filter(|p| p.name != "kc_dyn_cm").cloned().collect();
    info.params = Box::leak(rows.into_boxed_slice());
    let problems = phonate_core::params::table_mismatches(&info).expect("example parses");
    assert_eq!(problems, vec!["two_mass: field `kc_dyn_cm` is missing from the parameter table".to_string()]);
}
