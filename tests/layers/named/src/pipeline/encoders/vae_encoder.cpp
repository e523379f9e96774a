// Fixture: an encoder's file may name its kind.
const char* help = "train the pixel VAE";
