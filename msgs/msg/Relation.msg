# A directed relation subject -> object; a pair with several relation types is listed once
# per type.
# Index of the subject in SceneGraph.objects.
uint32 subject
# Index of the object in SceneGraph.objects.
uint32 object
# Relation name in the graph's vocabulary (e.g. "touching", "left of").
string relation_type
