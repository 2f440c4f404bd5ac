"""Attitude estimation: the paper's complementary filter, MultiWii's gravity-vector filter,
a bias-estimating quaternion filter and a VQF backend; node attitude_estimator."""
