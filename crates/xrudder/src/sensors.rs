//! Sensor models: depth, AHRS, gyro and DVL with noise, bias and bias drift.
