# Repository rules over the tracked files (tests/repository/check_tree.sh): nothing cites a
# document outside the repository, and no #include climbs out of its folder by a relative path.
# Skipped (77) outside a git work tree.
add_test(NAME Repository.CitesOnlyItsOwnFiles
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/repository/check_tree.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(Repository.CitesOnlyItsOwnFiles PROPERTIES
  LABELS unit TIMEOUT 60 SKIP_RETURN_CODE 77)
