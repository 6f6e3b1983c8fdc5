"""The paper's environments: Grid World from a text map and gymnasium classic control."""
