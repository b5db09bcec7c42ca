"""Pure discrete-time loop models: polynomials in z^-1, camera and motor effects, composition, frequency response, model files."""
