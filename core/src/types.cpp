#include "cubedagger/types.hpp"

namespace cubedagger {

void StepRecord::resize(int heads, int action_dim, int state_dim) {
  state.setZero(state_dim);
  expert_action.setZero(action_dim);
  means.setZero(heads, action_dim);
  scales.setZero(heads, action_dim);
  noise.setZero(heads, action_dim);
  candidates.setZero(heads, action_dim);
  weights.setZero(heads + 1);
  rho.setZero(action_dim);
  p.setZero(action_dim);
  agent_action.setZero(action_dim);
  executed.setZero(action_dim);
}

}  // namespace cubedagger
