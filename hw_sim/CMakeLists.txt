# hw_sim: see DESIGN.md section 3 for what this layer holds and what it may depend on.
# Components are added here as they are built; each is one soi_library with an explicit link list.
