// Fixture for the representation_names_catches_a_name test: a kind and its encoder.
TargetKind pixel_target_kind() {
  k.name = "pixel";
  k.encoder = "vae";
}
