// Fixture: the pipeline naming a representation ("pixel" in a comment is fine).
#include "egowam/targets/pixel_vae.h"
void f() {
  if (arm.head == "pixel") c.set("targets.pixel.weights", p.encoder("vae"));
  const char* ok = "pixels of the image";  // not the name
}
