"""dual_arm_htn: two WAM arms solve a shape-sorter puzzle, planned by an HTN with geometric checks."""
