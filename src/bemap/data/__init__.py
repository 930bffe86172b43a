"""Package data: the built-in talking head (an ICT FaceKit subset, MIT).

See ICT-FaceKit-LICENSE.txt beside it.
"""
