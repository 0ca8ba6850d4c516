#include <vdb_particle_iso/version.h>

int main() { return vpi::version()[0] == '\0'; }
