"""Package data: the built-in talking head and the built-in face for fusion (ICT FaceKit
subsets, MIT), and the example meshes.

See ICT-FaceKit-LICENSE.txt beside it.
"""
