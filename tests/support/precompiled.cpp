// The source that makes the test programs' precompiled header (tests/CMakeLists.txt,
// rigloop_test_pch): the header list is there; this file adds nothing to it.
