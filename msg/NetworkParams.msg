# A network in the core's one parameter representation.
# architecture: the network JSON format of docs/formats.md ("Network files") without the numbers:
#   "input" and "layers" with their types, sizes, activations and weight shapes.
# parameters: every weight and bias, flat, in layout order (layer by layer, weight then bias,
#   row-major), exactly the vector the optimizer steps and checkpoints store.
string architecture
float32[] parameters
