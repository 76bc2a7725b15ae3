// settee/scheduler/scoped_attach.hpp — a thread outside the pool works as one of its workers
// for a scope.
#pragma once

#include "settee/scheduler/executor.hpp"

namespace settee::scheduler {

/// Attaches the constructing thread to `exec` (Executor::attach) until destruction. When the
/// executor refuses (attached() is false) everything still works, through the shared path.
/// Construct and destroy on the same thread; not copyable.
///
///   ScopedAttach seat{exec};          // this thread steps the engine
///   for (int frame = 0; frame < n; ++frame) step(exec);   // submits go to our own deque
class ScopedAttach {
public:
    explicit ScopedAttach(Executor& exec) noexcept : exec_(exec), attached_(exec.attach()) {}
    ~ScopedAttach() {
        if (attached_) exec_.detach();
    }
    ScopedAttach(const ScopedAttach&) = delete;
    ScopedAttach& operator=(const ScopedAttach&) = delete;

    /// True when the thread works as a worker of the executor for this scope.
    [[nodiscard]] bool attached() const noexcept { return attached_; }

private:
    Executor& exec_;
    const bool attached_;
};

}  // namespace settee::scheduler
