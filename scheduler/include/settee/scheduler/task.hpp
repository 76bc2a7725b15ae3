// settee/scheduler/task.hpp — fork-join on any Executor without allocating per spawn.
//
// Design note
// -----------
// A Task<F> is a frame the spawner keeps (usually on its stack): the Job the executor queues, a
// completion counter, the callable, and a slot for its exception. fork() submits it; join()
// first asks the executor to hand it back untouched (try_take_back: on the work-stealing pool a
// pop of the caller's own deque) and, if that works, calls the callable inline — the common case
// costs a deque push, a deque pop and a direct call, no atomic RMW and no allocation. Only a task
// that another worker stole pays for the counter (one seq_cst RMW by the thief) and the wait.
//
// TaskGroup<F> holds many frames of one callable type in chunked storage it keeps between
// waits, and joins them newest first, so the owner's pops match its deque's LIFO order.
//
// Exceptions: a throwing callable's exception is stored in its frame and rethrown by join(); the
// group rethrows the first one in spawn order after every task of the group has finished.
#pragma once

#include <cstddef>
#include <exception>
#include <memory>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

#include "settee/scheduler/executor.hpp"
#include "settee/scheduler/wait_counter.hpp"

namespace settee::scheduler {

/// A forkable unit: construct, fork(), do other work, join(). Not copyable or movable while
/// forked. fork/join from the same thread; a joined Task may be forked again.
///
///   int a = 0;
///   Task t{exec, [&] { a = fib(n - 1); }};
///   t.fork();
///   int b = fib(n - 2);
///   t.join();                 // rethrows what the callable threw
///   return a + b;
template <class F>
class Task : private Job {
public:
    Task(Executor& exec, F f) : exec_(exec), pending_(exec), f_(std::move(f)) { fn = &run_stolen; }
    Task(const Task&) = delete;
    Task& operator=(const Task&) = delete;

    /// Makes the task available to other workers. Never blocks.
    void fork() noexcept {
        pending_.reset(1);  // nobody else can see the counter yet: no RMW on the fast path
        exec_.submit(*this);
    }

    /// Returns when the task has run: inline if nobody took it yet, else helping/suspending
    /// until the thief finishes. Rethrows the task's exception.
    void join() {
        if (exec_.try_take_back(*this)) {
            f_();
            return;
        }
        exec_.wait(pending_);
        if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
    }

private:
    // Runs on the worker that stole the task.
    static void run_stolen(Job& j) noexcept {
        auto& self = static_cast<Task&>(j);
        try {
            self.f_();
        } catch (...) {
            self.error_ = std::current_exception();
        }
        self.pending_.done();  // last access to *this: the joiner may return right after.
    }

    Executor& exec_;
    WaitCounter pending_;
    F f_;
    std::exception_ptr error_;
};

template <class F>
Task(Executor&, F) -> Task<F>;

/// Runs `a` and `b` potentially in parallel and returns when both are done (rayon::join).
template <class A, class B>
void fork_join(Executor& exec, A&& a, B&& b) {
    Task ta{exec, [&a] { a(); }};
    ta.fork();
    try {
        b();
    } catch (...) {
        ta.join();  // never leave a forked frame behind on the stack
        throw;
    }
    ta.join();
}

/// Many tasks of one callable type, spawned by one thread and waited on together. Storage is
/// kept across wait(), so a reused group does not allocate in steady state.
///
///   TaskGroup<std::function<void()>> g{exec};   // or a lambda type via make_task_group
///   for (int i = 0; i < n; ++i) g.run([i] { work(i); });
///   g.wait();
template <class F>
class TaskGroup {
public:
    explicit TaskGroup(Executor& exec) : exec_(exec) {}
    TaskGroup(const TaskGroup&) = delete;
    TaskGroup& operator=(const TaskGroup&) = delete;
    ~TaskGroup() {
        // Never destroy frames that might still run.
        try {
            wait();
        } catch (...) {
        }
        for (std::size_t c = 0; c < chunks_.size(); ++c) ::operator delete(chunks_[c], std::align_val_t{alignof(Frame)});
    }

    /// Forks `f`. Only the thread that owns the group calls run() and wait().
    template <class G>
    void run(G&& f) {
        const std::size_t chunk = size_ / kChunk, slot = size_ % kChunk;
        if (chunk == chunks_.size())
            chunks_.push_back(::operator new(sizeof(Frame) * kChunk, std::align_val_t{alignof(Frame)}));
        Frame* frame = ::new (static_cast<Frame*>(chunks_[chunk]) + slot) Frame(exec_, F(std::forward<G>(f)));
        ++size_;
        frame->fork();
    }

    /// Joins every task run() since the last wait(), newest first; then rethrows the first
    /// exception in run() order, if any.
    void wait() {
        std::exception_ptr first;
        while (size_ != 0) {
            --size_;
            Frame* frame = static_cast<Frame*>(chunks_[size_ / kChunk]) + size_ % kChunk;
            try {
                frame->join();
            } catch (...) {
                first = std::current_exception();  // later frames are joined first: keep the earliest
            }
            frame->~Frame();
        }
        if (first) std::rethrow_exception(first);
    }

    [[nodiscard]] std::size_t pending() const noexcept { return size_; }

private:
    using Frame = Task<F>;
    static constexpr std::size_t kChunk = 256;

    Executor& exec_;
    std::vector<void*> chunks_;
    std::size_t size_ = 0;
};

}  // namespace settee::scheduler
