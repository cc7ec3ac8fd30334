//! PHANToM Premium 1.5 model (chapter 2 of the thesis).
