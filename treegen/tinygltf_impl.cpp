// The one tinygltf implementation in Canopy (target canopy_tinygltf). Images are never needed
// (trees carry no textures), so stb_image is left out; link canopy_tinygltf instead of defining
// TINYGLTF_IMPLEMENTATION anywhere else.
#define TINYGLTF_IMPLEMENTATION
#include <tiny_gltf.h>
