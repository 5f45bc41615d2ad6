//! formation_node
