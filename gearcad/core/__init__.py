"""The numeric core (numpy and scipy only): the template schema and the design, the FS tooth
profile, the deformation models and kinematics, the meshing equation, the conjugate solve,
circle fitting, the CS flank and the analysis that ties them together."""
