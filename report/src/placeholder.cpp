// Placeholder so the library has a source until the first real one lands;
// delete it then.
namespace freefloat::report {}
