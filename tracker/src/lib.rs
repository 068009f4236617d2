//! The paper's tracker: Gabor jets, saccadic search, model-based adjustment, imitation.
