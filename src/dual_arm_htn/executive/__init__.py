"""The executive: observe -> plan -> execute -> examine -> re-plan (see :mod:`.runner`)."""
