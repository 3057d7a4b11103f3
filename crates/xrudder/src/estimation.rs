//! State estimation: Kalman filters producing the plane states from the sensors.
