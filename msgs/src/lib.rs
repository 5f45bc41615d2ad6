//! formation_msgs
