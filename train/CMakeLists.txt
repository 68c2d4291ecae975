# lsf_train: features, models, differentiable shading op, trainer, checkpoints, export.
lsf_add_library(lsf_train
  INCLUDE_DIRS $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  PUBLIC_DEPS lsf_core lsf_model lsf_autodiff lsf_datasets)
