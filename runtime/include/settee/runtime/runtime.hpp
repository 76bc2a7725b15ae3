// settee/runtime/runtime.hpp — everything a user of the task-graph runtime needs.
#pragma once

#include "settee/runtime/callback_adapter.hpp"
#include "settee/runtime/compiled_graph.hpp"
#include "settee/runtime/cycle_error.hpp"
#include "settee/runtime/data_handle.hpp"
#include "settee/runtime/graph.hpp"
#include "settee/runtime/reduction.hpp"
#include "settee/runtime/run_params.hpp"
#include "settee/runtime/scalar_reduction.hpp"
#include "settee/runtime/strategy.hpp"
#include "settee/runtime/task_context.hpp"
#include "settee/runtime/task_id.hpp"
