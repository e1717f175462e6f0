"""Feature definitions: the vocabulary shared by true rewards, the candidates and the learner."""
