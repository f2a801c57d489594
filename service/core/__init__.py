"""The planning core: objects, scene, grasps, conflicts, costs, the choice model, metrics and the search.

Tensors and dataclasses only: it knows nothing of the wire schema, HTTP or zenoh (`service.runtime` converts).
"""
