// A SurfaceModel without fit() must fail to compile with a message naming the member.
// expect: SurfaceModel: needs `void fit
#include "gestalt/primitive/plane_model.hpp"

struct NotASurfaceModel {};

static_assert(gestalt::check_surface_model<NotASurfaceModel>());
int main() { return 0; }
