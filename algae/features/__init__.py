"""Feature definitions: the typed vocabulary shared by true rewards, the grammar and the learner."""
