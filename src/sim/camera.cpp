// Filled in by the sensor model.
