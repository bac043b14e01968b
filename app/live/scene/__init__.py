"""The live 3D scene: the brake's meshes, what is drawn over them, and the adapter that owns the handles."""
