//! formation_tests
