// CollisionPipeline and its components (collision_pipeline.hpp).
#include "settee/sim/collision/collision_pipeline.hpp"

#include <algorithm>
#include <memory>
#include <string>
#include <unordered_map>

#include "settee/sim/collision/contact_mapping.hpp"
#include "settee/sim/core/node.hpp"
#include "settee/sim/core/scene.hpp"

namespace settee::sim {

namespace {

/// The collision models of `node`'s subtree, depth first, a node's objects in element order.
void gather(Node& node, std::vector<CollisionModel*>& out) {
    for (Object* o : node.objects())
        if (auto* m = dynamic_cast<CollisionModel*>(o)) out.push_back(m);
    for (Node* c : node.children()) gather(*c, out);
}

Node& common_ancestor(Node& a, Node& b) {
    for (Node* x = &a; x; x = x->parent())
        for (Node* y = &b; y; y = y->parent())
            if (x == y) return *x;
    return a;  // unreachable within one scene: the root is common
}

/// [begin, end) of block `b` of `nb` nearly equal blocks over n (DataHandle::block's split).
std::pair<std::size_t, std::size_t> block_range(std::size_t n, std::uint64_t b, std::uint64_t nb) {
    const std::size_t q = n / nb, r = n % nb;
    const std::size_t begin = b * q + std::min<std::size_t>(b, r);
    return {begin, begin + q + (b < r ? 1 : 0)};
}

Aabb element_box(const CollisionElement& e, std::span<const Vec3> x) {
    Aabb b;
    for (std::uint8_t k = 0; k < e.count; ++k) b.add(x[e.v[k]], e.radius);
    return b;
}

/// A model's boxes as its box task writes them: [0] the model's (the broad phase's), [1 + j] its
/// element j's, grown by the element's radius (the narrow phase's).
void refit(const CollisionModel& m, std::span<const Vec3> x, std::span<Aabb> boxes) {
    boxes[0] = m.bounding_box(x);
    const std::span<const CollisionElement> e = m.elements();
    for (std::size_t j = 0; j < e.size(); ++j) boxes[1 + j] = element_box(e[j], x);
}

/// A model's tree over its element boxes (`boxes`, refit's [1..]), refit in its box task.
void refit_tree(std::span<const Aabb> boxes, BoxTree& tree) { tree.refit(boxes.subspan(1)); }

bool in_sorted(std::span<const std::uint32_t> sorted, std::uint32_t v) {
    return std::binary_search(sorted.begin(), sorted.end(), v);
}

bool sorted_lists_meet(std::span<const std::uint32_t> a, std::span<const std::uint32_t> b) {
    for (std::size_t i = 0, j = 0; i < a.size() && j < b.size();) {
        if (a[i] == b[j]) return true;
        a[i] < b[j] ? ++i : ++j;
    }
    return false;
}

/// Whether element `i` of the pair's first model and `j` of its second, two models of one node
/// (one state), are left out of the narrow phase: SOFA's canCollideWithElement, but for a
/// model against itself each pair once (j < i) and elements sharing a vertex always.
bool skipped_on_one_state(const ModelPair& p, std::uint32_t i, std::uint32_t j) {
    if (p.first == p.second && j >= i) return true;
    const CollisionElement& a = p.first->elements()[i];
    const CollisionElement& b = p.second->elements()[j];
    for (std::uint8_t x = 0; x < a.count; ++x)
        for (std::uint8_t y = 0; y < b.count; ++y)
            if (a.v[x] == b.v[y]) return true;
    // The neighbourhoods SOFA's models skip besides (both models see one topology).
    using K = ElementKind;
    const CollisionModel& m = *p.first;
    const K k1 = p.first->element_kind(), k2 = p.second->element_kind();
    if (k1 == K::point && k2 == K::point)  // neighbours, or a neighbour in common
        return in_sorted(m.neighbours(a.v[0]), b.v[0]) || sorted_lists_meet(m.neighbours(a.v[0]), m.neighbours(b.v[0]));
    if (k1 == K::line && k2 == K::line)  // an edge joins an end of one to an end of the other
        for (std::uint8_t x = 0; x < 2; ++x)
            for (std::uint8_t y = 0; y < 2; ++y)
                if (in_sorted(m.neighbours(a.v[x]), b.v[y])) return true;
    if (k1 == K::line && k2 == K::point)  // the point is on an edge at one of the line's ends
        for (std::uint8_t x = 0; x < 2; ++x)
            if (in_sorted(m.neighbours(a.v[x]), b.v[0])) return true;
    return false;
}

/// The narrow phase of elements [begin, end) of the pair's first model against all of the second;
/// `boxes1` and `boxes2` are the models' element boxes (refit's [1..]), `tree2` the second
/// model's tree over `boxes2`.
void narrow_block(const ModelPair& p, double alarm, std::size_t begin, std::size_t end, std::span<const Vec3> x1,
                  std::span<const Vec3> x2, std::span<const Aabb> boxes1, std::span<const Aabb> boxes2,
                  const BoxTree& tree2, std::vector<Contact>& out) {
    const std::span<const CollisionElement> e1 = p.first->elements(), e2 = p.second->elements();
    if (begin == end) return;
    // Element i's candidates are exactly the j with boxes2[j] near boxes1[i], in ascending j (the
    // order of the plain double loop: the response keeps the first of equally close contacts).
    // They are narrowed in three levels: the block, groups of `group` consecutive elements (a
    // mesh's neighbouring elements tend to have neighbouring indices, so a group's box is
    // small), and the element. A j near a box is near any box holding it, so each level's list
    // is a superset of the next one's: a list of at most `short_list` is filtered in its
    // (ascending) order, a longer one is replaced by a tree query, and an empty one skips all
    // the elements below it (most blocks and groups of a pair whose models only interlock).
    // The sizes are the fastest of those tried on SOFA's torus chain (groups of 2, 4 and 8,
    // lists of 16, 32 and 64, leaves of 2, 4 and 8), by instructions of the narrow phase.
    constexpr std::size_t group = 4, short_list = 32;
    const std::size_t groups = (end - begin + group - 1) / group;
    std::vector<Aabb> group_box(groups);
    Aabb mine;
    for (std::size_t g = 0; g < groups; ++g) {
        Aabb& b = group_box[g];
        for (std::size_t i = begin + g * group; i < std::min(end, begin + (g + 1) * group); ++i) {
            b.min = b.min.cwiseMin(boxes1[i].min);
            b.max = b.max.cwiseMax(boxes1[i].max);
        }
        mine.min = mine.min.cwiseMin(b.min);
        mine.max = mine.max.cwiseMax(b.max);
    }
    std::vector<std::uint32_t> near, near_group, candidates;
    tree2.query(mine, alarm, boxes2, near);
    if (near.empty()) return;
    // `to` = the j of `from` (a superset, ascending) near box `q`.
    const auto narrow = [&](const std::vector<std::uint32_t>& from, const Aabb& q, std::vector<std::uint32_t>& to) {
        if (from.size() > short_list) {
            tree2.query(q, alarm, boxes2, to);
            return;
        }
        to.clear();
        for (const std::uint32_t j : from)
            if (q.near(boxes2[j], alarm)) to.push_back(j);
    };
    // Calls `test(i, j)` for the candidates of every element of the block, in ascending i then j.
    const auto each_candidate = [&](const auto& test) {
        for (std::size_t g = 0; g < groups; ++g) {
            narrow(near, group_box[g], near_group);
            if (near_group.empty()) continue;
            for (std::size_t i = begin + g * group; i < std::min(end, begin + (g + 1) * group); ++i) {
                narrow(near_group, boxes1[i], candidates);
                for (const std::uint32_t j : candidates) test(i, j);
            }
        }
    };
    const ElementKind k1 = p.first->element_kind(), k2 = p.second->element_kind();
    const bool one_state = p.first->node() == p.second->node();
    const auto skipped = [&](std::size_t i, std::uint32_t j) {
        return one_state && skipped_on_one_state(p, static_cast<std::uint32_t>(i), j);
    };
    if (k1 == ElementKind::triangle && k2 == ElementKind::triangle) {
        const std::span<const std::uint8_t> f1 = p.first->triangle_flags(), f2 = p.second->triangle_flags();
        each_candidate([&](std::size_t i, std::uint32_t j) {
            if (skipped(i, j)) return;
            triangle_triangle(e1[i], f1[i], static_cast<std::uint32_t>(i), e1.size(), x1, e2[j], f2[j], j, x2, alarm,
                              out);
        });
        return;
    }
    each_candidate([&](std::size_t i, std::uint32_t j) {
        if (skipped(i, j)) return;
        if (proximity(k1, e1[i], x1, k2, e2[j], x2, alarm, out)) {
            out.back().element1 = static_cast<std::uint32_t>(i);
            out.back().element2 = j;
            out.back().id = p.id_from_first ? out.back().element1 : out.back().element2;
        }
    });
}

/// The pair's response contacts from its blocks' (ModelPair::responses): one per id, the closest.
void keep_closest(std::span<const ContactBlock* const> blocks, std::vector<Contact>& out) {
    out.clear();
    const auto value = [&](const Contact& c) { return c.distance - c.end1.radius - c.end2.radius; };
    std::vector<const Contact*> all;
    for (const ContactBlock* b : blocks)
        for (const Contact& c : b->contacts) all.push_back(&c);
    std::uint32_t ids = 0;
    for (const Contact* c : all) ids = std::max(ids, c->id + 1);
    std::vector<std::int64_t> best(ids, -1);
    std::vector<char> keep(all.size(), 0);
    for (std::size_t i = 0; i < all.size(); ++i) {
        std::int64_t& b = best[all[i]->id];
        if (b >= 0 && value(*all[static_cast<std::size_t>(b)]) <= value(*all[i])) continue;  // the earlier stays
        if (b >= 0) keep[static_cast<std::size_t>(b)] = 0;
        keep[i] = 1;
        b = static_cast<std::int64_t>(i);
    }
    for (std::size_t i = 0; i < all.size(); ++i)
        if (keep[i]) out.push_back(*all[i]);
}

}  // namespace

// ---- components -----------------------------------------------------------------------------

void ProximityIntersection::init(Scene&) {
    if (!(*alarm_distance >= 0)) throw error("field 'alarmDistance' must not be negative");
    if (!(*contact_distance >= 0)) throw error("field 'contactDistance' must not be negative");
    if (*use_surface_normals) throw error("useSurfaceNormals=\"1\" is not supported yet (normals are closest-point ones)");
}

ProximityOptions ProximityIntersection::options() const {
    ProximityOptions o;
    o.alarm_distance = *alarm_distance;
    o.contact_distance = *contact_distance;
    o.point_point = *use_point_point;
    o.line_point = *use_line_point;
    o.line_line = *use_line_line;
    o.sphere_triangle = *use_sphere_triangle;
    o.triangle_triangle = new_proximity_;
    return o;
}

void CollisionResponse::init(Scene&) {
    if (*response != "PenalityContactForceField" && *response != "default")
        throw error("response=\"" + *response +
                    "\" is not supported: the responses are \"PenalityContactForceField\" and \"default\" (the same)");
}

void CollisionPipeline::init(Scene&) {
    // The simulation runs the root's pipeline (SOFA's animation loop does the same).
    if (node()->parent()) throw error("a collision pipeline belongs in the root node");
    BroadPhase* broad = node()->find<BroadPhase>();
    if (!broad) throw error("needs a broad phase (BruteForceBroadPhase or DirectSAP) in its node");
    broad_ = broad;
    if (!broad->with_narrow_phase() && !node()->find<NarrowPhase>())
        throw error("needs a narrow phase (BVHNarrowPhase) in its node");
    intersection_ = node()->find<ProximityIntersection>();
    if (!intersection_) throw error("needs an intersection method (MinProximityIntersection) in its node");
    if (!node()->find<CollisionResponse>()) throw error("needs a contact manager (CollisionResponse) in its node");
    prepared_ = false;
}

// ---- pairs ----------------------------------------------------------------------------------

void CollisionPipeline::prepare() {
    prepared_ = true;
    models_.clear();
    gather(*node(), models_);
    boxes_.resize(models_.size());
    trees_.assign(models_.size(), std::vector<BoxTree>(1));
    std::vector<Aabb> rest;
    for (std::size_t i = 0; i < models_.size(); ++i) {
        boxes_[i].assign(1 + models_[i]->elements().size(), Aabb{});
        // The tree's topology from the boxes at the first detection's positions; a model that
        // moves refits it each step in its box task, one that does not keeps it as built.
        const bool moving = *models_[i]->moving;
        std::vector<Aabb>& at_rest = moving ? rest : boxes_[i];
        at_rest.assign(boxes_[i].size(), Aabb{});
        refit(*models_[i], *models_[i]->state().position, at_rest);
        trees_[i].front().build(std::span<const Aabb>(at_rest).subspan(1));
    }
    pairs_.clear();
    const ProximityOptions o = intersection_->options();
    for (std::size_t i = 0; i < models_.size(); ++i)
        for (std::size_t j = i; j < models_.size(); ++j) {
            CollisionModel* a = models_[i];
            CollisionModel* b = models_[j];
            // j == i: the model against itself (selfCollision), first in its model's pairs.
            if (!a->can_collide_with(*b)) continue;
            // SOFA's broad phase pairs each model with the earlier ones, the later first, then
            // swaps them into the test's order: for two models of one kind the later is first
            // (which decides the contacts' ids, so which duplicates the response drops).
            const std::optional<bool> swap = ordered_kinds(b->element_kind(), a->element_kind(), o);
            if (!swap) continue;
            auto p = std::make_unique<ModelPair>();
            p->first = *swap ? a : b;
            p->second = *swap ? b : a;
            p->contact_distance = o.contact_distance + *a->contact_distance + *b->contact_distance;
            // SOFA's DetectionOutput ids: the sphere of sphere-point; the point or sphere of
            // triangle-, line-point and -sphere; the element of the larger model otherwise.
            using K = ElementKind;
            const K k1 = p->first->element_kind(), k2 = p->second->element_kind();
            if (k1 == K::sphere && k2 == K::point)
                p->id_from_first = true;
            else if (k1 == K::triangle || (k1 == K::line && k2 != K::line))
                p->id_from_first = false;
            else
                p->id_from_first = p->first->elements().size() > p->second->elements().size();
            pairs_.push_back(std::move(p));
        }
    responses_.assign(pairs_.size(), ContactBlock{});
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
        pairs_[k]->responses = &responses_;
        pairs_[k]->index = static_cast<std::uint32_t>(k);
    }
}

void CollisionPipeline::emit_detection(StepBuilder& sb) {
    if (!prepared_) prepare();
    std::unordered_map<const CollisionModel*, std::size_t> at;
    for (std::size_t i = 0; i < models_.size(); ++i) at.emplace(models_[i], i);
    const auto index = [&](const CollisionModel* m) { return at.at(m); };
    std::vector<runtime::DataHandle> box(models_.size()), tree(models_.size());
    std::vector<bool> used(models_.size(), false);
    for (const auto& p : pairs_) used[index(p->first)] = used[index(p->second)] = true;
    // Boxes and trees of the moving models, refit every step.
    for (std::size_t i = 0; i < models_.size(); ++i) {
        if (!used[i]) continue;
        CollisionModel* m = models_[i];
        const std::string name = StepBuilder::qualified(*m);
        box[i] = sb.storage(name + ".box", boxes_[i]);
        tree[i] = sb.storage(name + ".tree", trees_[i]);
        if (!*m->moving) continue;
        const runtime::DataHandle x = sb.coord(m->state(), vec::position), bh = box[i], th = tree[i];
        sb.graph()
            .emit(name + ".boundingBox", [m, x, bh, th](runtime::TaskContext& ctx) {
                const std::span<Aabb> boxes = ctx.data<Aabb>(bh);
                refit(*m, ctx.data<const Vec3>(x), boxes);
                refit_tree(boxes, ctx.data<BoxTree>(th)[0]);
            })
            .read(x)
            .write(bh)
            .write(th)
            .category("collision");
    }
    if (broad_->sweep())
        emit_sweep(sb, box, tree, used);
    else
        emit_pairs(sb, box, tree);
}

void CollisionPipeline::emit_pairs(StepBuilder& sb, const std::vector<runtime::DataHandle>& box,
                                   const std::vector<runtime::DataHandle>& tree) {
    const double alarm0 = *intersection_->alarm_distance;
    std::unordered_map<const CollisionModel*, std::size_t> at;
    for (std::size_t i = 0; i < models_.size(); ++i) at.emplace(models_[i], i);
    const auto index = [&](const CollisionModel* m) { return at.at(m); };
    // Each model's qualified name once (building one walks its node path): a scene of n models
    // has up to n^2 / 2 pairs.
    std::vector<std::string> model_name(models_.size());
    const auto name_of = [&](const CollisionModel* m) -> const std::string& {
        std::string& q = model_name[index(m)];
        if (q.empty()) q = StepBuilder::qualified(*m);
        return q;
    };
    for (const auto& pp : pairs_) {
        ModelPair* p = pp.get();
        // A model against itself, or two models of one node, read one box, tree or state through
        // both handles: each is declared once.
        const bool self = p->first == p->second, one_state = &p->first->state() == &p->second->state();
        const std::string name = self ? "collision " + name_of(p->first) + " self"
                                      : "collision " + name_of(p->first) + " " + name_of(p->second);
        const double alarm = alarm0 + *p->first->contact_distance + *p->second->contact_distance;
        const runtime::DataHandle b1 = box[index(p->first)], b2 = box[index(p->second)];
        const runtime::DataHandle ov = sb.storage(name + ".near", p->overlap);
        runtime::TaskBuilder broad =
            sb.graph()
                .emit(name + ".broad", [b1 = b1.sub(0, 1), b2 = b2.sub(0, 1), ov, alarm](runtime::TaskContext& ctx) {
                    ctx.data<PairOverlap>(ov)[0].near = ctx.data<const Aabb>(b1)[0].near(ctx.data<const Aabb>(b2)[0], alarm);
                })
                .read(b1.sub(0, 1));
        if (!self) broad.read(b2.sub(0, 1));
        broad.write(ov).category("collision");
        const std::size_t n = p->first->elements().size();
        const std::uint64_t nb = sb.blocks(n);
        if (p->blocks.size() != nb) p->blocks.assign(nb, ContactBlock{});  // contacts start empty
        const runtime::DataHandle out = sb.storage(name + ".contacts", p->blocks);
        const runtime::DataHandle x1 = sb.coord(p->first->state(), vec::position);
        const runtime::DataHandle x2 = sb.coord(p->second->state(), vec::position);
        // The element boxes (refit's [1..]); a model without elements has no contacts.
        const std::size_t n2 = p->second->elements().size();
        const runtime::DataHandle e1 = n > 0 ? b1.sub(1, 1 + n) : b1, e2 = n2 > 0 ? b2.sub(1, 1 + n2) : b2;
        const runtime::DataHandle t2 = tree[index(p->second)];
        for (std::uint64_t b = 0; b < nb && n > 0 && n2 > 0; ++b) {
            // Named copies, not a structured binding: lambdas capture those only from C++20
            // compilers newer than clang 14 (the asan tree's).
            const auto range = block_range(n, b, nb);
            const auto begin = range.first, end = range.second;
            const runtime::DataHandle ob = out.sub(b, b + 1);
            runtime::TaskBuilder t =
                sb.graph()
                    .emit(name + ".narrow", [p, alarm, begin, end, ov, x1, x2, e1, e2, t2, ob](runtime::TaskContext& ctx) {
                        std::vector<Contact>& found = ctx.data<ContactBlock>(ob)[0].contacts;
                        found.clear();
                        if (!ctx.data<const PairOverlap>(ov)[0].near) return;
                        narrow_block(*p, alarm, begin, end, ctx.data<const Vec3>(x1), ctx.data<const Vec3>(x2),
                                     ctx.data<const Aabb>(e1), ctx.data<const Aabb>(e2),
                                     ctx.data<const BoxTree>(t2)[0], found);
                    })
                    .read(ov)
                    .read(x1);
            if (!one_state) t.read(x2);
            t.read(e1);
            if (!self) t.read(e2);
            t.read(t2).write(ob).category("collision");
        }
        const runtime::DataHandle kept = sb.storage("collision.responses", responses_).sub(p->index, p->index + 1);
        sb.graph()
            .emit(name + ".keepClosest", [out, kept](runtime::TaskContext& ctx) {
                const std::span<const ContactBlock> blocks = ctx.data<const ContactBlock>(out);
                std::vector<const ContactBlock*> in(blocks.size());
                for (std::size_t b = 0; b < blocks.size(); ++b) in[b] = &blocks[b];
                keep_closest(in, ctx.data<ContactBlock>(kept)[0].contacts);
            })
            .read(out)
            .write(kept)
            .category("collision");
    }
}

void CollisionPipeline::emit_sweep(StepBuilder& sb, const std::vector<runtime::DataHandle>& box,
                                   const std::vector<runtime::DataHandle>& tree, const std::vector<bool>& used) {
    const double alarm0 = *intersection_->alarm_distance;
    // The models of some pair, numbered in scene order: the sweep's boxes.
    constexpr std::uint32_t none = ~std::uint32_t{0};
    std::vector<std::uint32_t> compact(models_.size(), none);
    std::vector<std::size_t> model_of;
    for (std::size_t i = 0; i < models_.size(); ++i)
        if (used[i]) {
            compact[i] = static_cast<std::uint32_t>(model_of.size());
            model_of.push_back(i);
        }
    const std::size_t nu = model_of.size();
    std::unordered_map<const CollisionModel*, std::uint32_t> at;
    for (std::size_t i = 0; i < models_.size(); ++i)
        if (used[i]) at.emplace(models_[i], compact[i]);

    // Per pair what the tasks need, and the pair of two models (a dense table: the models of a
    // scene are hundreds at most, and the lookup is on the sweep's path).
    struct PairInfo {
        ModelPair* pair;
        std::uint32_t u1, u2;
        double alarm;
        std::size_t n1;
        std::uint64_t nb;
        bool testable;  // both models have elements (brute force emits no narrow task otherwise)
    };
    auto info = std::make_shared<std::vector<PairInfo>>();
    auto table = std::make_shared<std::vector<std::int32_t>>(nu * nu, -1);
    auto self_pairs = std::make_shared<std::vector<std::uint32_t>>();  // models against themselves
    double margin = 0;
    std::uint64_t widest = 1;
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
        ModelPair* p = pairs_[k].get();
        PairInfo pi{p, at.at(p->first), at.at(p->second),
                    alarm0 + *p->first->contact_distance + *p->second->contact_distance, p->first->elements().size(),
                    sb.blocks(p->first->elements().size()),
                    !p->first->elements().empty() && !p->second->elements().empty()};
        margin = std::max(margin, pi.alarm);
        if (pi.testable) widest = std::max(widest, pi.nb);
        if (p->first == p->second)
            self_pairs->push_back(static_cast<std::uint32_t>(k));  // the sweep meets distinct boxes only
        else
            (*table)[pi.u1 * nu + pi.u2] = (*table)[pi.u2 * nu + pi.u1] = static_cast<std::int32_t>(k);
        info->push_back(pi);
    }
    // Narrow tasks: enough for two or more per worker on a pile, and for the blocks of the
    // largest pair; a fixed number, so the structure does not follow which pairs are near.
    const std::size_t tasks = std::clamp<std::size_t>(std::max<std::size_t>(nu / 16, widest), 1, 32);
    if (sweep_results_.size() != tasks) sweep_results_.assign(tasks, SweepResults{});
    const runtime::DataHandle list = sb.storage("collision.sweep.list", sweep_list_);
    const runtime::DataHandle results = sb.storage("collision.sweep.results", sweep_results_);
    const runtime::DataHandle filled = sb.storage("collision.sweep.filled", sweep_filled_);

    std::vector<runtime::DataHandle> model_box(nu), element_boxes(nu), trees(nu), positions(nu), distinct_positions;
    std::unordered_map<const void*, runtime::DataHandle> state_position;
    for (std::size_t u = 0; u < nu; ++u) {
        const CollisionModel* m = models_[model_of[u]];
        const std::size_t n = m->elements().size();
        model_box[u] = box[model_of[u]].sub(0, 1);
        element_boxes[u] = n > 0 ? box[model_of[u]].sub(1, 1 + n) : box[model_of[u]];
        trees[u] = tree[model_of[u]];
        positions[u] = sb.coord(m->state(), vec::position);
        if (state_position.emplace(&m->state(), positions[u]).second) distinct_positions.push_back(positions[u]);
    }

    runtime::TaskBuilder sweep = sb.graph().emit("collision.sweep", [info, table, self_pairs, nu, margin, model_box,
                                                                     list](runtime::TaskContext& ctx) {
        SweepList& l = ctx.data<SweepList>(list)[0];
        l.boxes.resize(nu);
        for (std::size_t u = 0; u < nu; ++u) l.boxes[u] = ctx.data<const Aabb>(model_box[u])[0];
        l.sap.find_pairs(l.boxes, margin, l.found);
        // The candidates to pairs, each through brute force's own test, then in pair order.
        l.near.clear();
        for (const auto& [a, b] : l.found) {
            const std::int32_t k = (*table)[a * nu + b];
            if (k < 0) continue;
            const PairInfo& pi = (*info)[static_cast<std::size_t>(k)];
            if (pi.testable && l.boxes[pi.u1].near(l.boxes[pi.u2], pi.alarm))
                l.near.push_back(static_cast<std::uint32_t>(k));
        }
        // A model against itself: brute force's box test of its box with itself (false only for
        // an empty box).
        for (const std::uint32_t k : *self_pairs) {
            const PairInfo& pi = (*info)[k];
            if (pi.testable && l.boxes[pi.u1].near(l.boxes[pi.u1], pi.alarm)) l.near.push_back(k);
        }
        std::sort(l.near.begin(), l.near.end());
        l.items.clear();
        for (const std::uint32_t k : l.near) {
            const PairInfo& pi = (*info)[k];
            for (std::uint64_t b = 0; b < pi.nb; ++b) {
                const auto range = block_range(pi.n1, b, pi.nb);
                l.items.push_back({k, static_cast<std::uint32_t>(range.first), static_cast<std::uint32_t>(range.second)});
            }
        }
    });
    for (const runtime::DataHandle& h : model_box) sweep.read(h);
    sweep.write(list).category("collision");

    for (std::size_t s = 0; s < tasks; ++s) {
        const runtime::DataHandle mine = results.sub(s, s + 1);
        runtime::TaskBuilder t = sb.graph().emit(
            "collision.narrow",
            [info, list, mine, s, tasks, positions, element_boxes, trees](runtime::TaskContext& ctx) {
                const SweepList& l = ctx.data<const SweepList>(list)[0];
                std::vector<ContactBlock>& out = ctx.data<SweepResults>(mine)[0].blocks;
                const std::size_t count = s < l.items.size() ? (l.items.size() - s + tasks - 1) / tasks : 0;
                out.resize(count);
                for (std::size_t q = 0; q < count; ++q) {
                    const SweepItem& it = l.items[s + q * tasks];
                    const PairInfo& pi = (*info)[it.pair];
                    out[q].contacts.clear();
                    narrow_block(*pi.pair, pi.alarm, it.begin, it.end, ctx.data<const Vec3>(positions[pi.u1]),
                                 ctx.data<const Vec3>(positions[pi.u2]), ctx.data<const Aabb>(element_boxes[pi.u1]),
                                 ctx.data<const Aabb>(element_boxes[pi.u2]),
                                 ctx.data<const BoxTree>(trees[pi.u2])[0], out[q].contacts);
                }
            });
        t.read(list);
        for (const runtime::DataHandle& h : distinct_positions) t.read(h);
        for (const runtime::DataHandle& h : element_boxes) t.read(h);
        for (const runtime::DataHandle& h : trees) t.read(h);
        t.write(mine).category("collision");
    }

    // The response contacts of every pair (the force fields of the touching ones read theirs in
    // the next step).
    const runtime::DataHandle response = sb.storage("collision.responses", responses_);
    runtime::TaskBuilder keep = sb.graph().emit(
        "collision.response", [list, results, filled, response, tasks](runtime::TaskContext& ctx) {
            const SweepList& l = ctx.data<const SweepList>(list)[0];
            const std::span<const SweepResults> r = ctx.data<const SweepResults>(results);
            SweepFilled& f = ctx.data<SweepFilled>(filled)[0];
            const std::span<ContactBlock> all = ctx.data<ContactBlock>(response);
            for (const std::uint32_t k : f.pairs) all[k].contacts.clear();
            f.pairs.clear();
            for (std::size_t i = 0; i < l.items.size();) {
                const std::uint32_t k = l.items[i].pair;
                f.scratch.clear();
                for (; i < l.items.size() && l.items[i].pair == k; ++i) f.scratch.push_back(&r[i % tasks].blocks[i / tasks]);
                std::vector<Contact>& kept = all[k].contacts;
                keep_closest(f.scratch, kept);
                if (!kept.empty()) f.pairs.push_back(k);
            }
        });
    keep.read(list).read(results).write(filled).write(response).category("collision");
}

// ---- response ----------------------------------------------------------------------------------

std::size_t CollisionPipeline::contact_count() const noexcept {
    std::size_t n = 0;
    for (const auto& p : pairs_) n += p->contact_count();
    return n;
}

bool CollisionPipeline::pair_near(std::size_t k) const {
    if (broad_->sweep()) {
        const std::vector<std::uint32_t>& near = sweep_list_.front().near;  // sorted
        return std::binary_search(near.begin(), near.end(), static_cast<std::uint32_t>(k));
    }
    return pairs_[k]->overlap.front().near;
}

/// The smallest contact state (the default of CollisionPipeline::min_contact_capacity). A
/// pair's contacts start few and grow as its models interlock: in SOFA's torus chain pairs
/// first touch with 1 to 4 contacts and reach up to 38. With a minimum of 8 the chain rebuilt
/// its step graph 24 more times in 100 steps (71 instead of 47), with 16 13 more, with 32 5
/// more, with 64 none; a slot costs a few vectors of one Vec3 each (some kilobytes per state)
/// and a few copies a step, a rebuild some milliseconds.
constexpr std::uint32_t kMinContactCapacity = 64;

CollisionPipeline::CollisionPipeline() : min_capacity_(kMinContactCapacity) {}

namespace {

/// The most contacts the pair's response can keep: one per contact id, and the ids are the
/// elements of one model, except triangle-triangle's (3 per triangle of the first, 12 per
/// triangle of the second).
std::size_t max_contacts(const ModelPair& p) {
    if (p.first->element_kind() == ElementKind::triangle && p.second->element_kind() == ElementKind::triangle)
        return 3 * p.first->elements().size() + 12 * p.second->elements().size();
    return (p.id_from_first ? p.first : p.second)->elements().size();
}

/// The capacity of a pair's contact states holding `count` contacts: a power of two of at least
/// the minimum (a pair whose count grows steadily rebuilds a logarithmic number of times), never
/// above what the pair can keep (a pair of spheres has one slot), and never empty (a state's
/// buffer has one element at least, and binding checks the size).
std::uint32_t capacity_for(const ModelPair& p, std::size_t count, std::uint32_t min) {
    std::size_t c = std::max<std::uint32_t>(min, 1);
    while (c < count) c *= 2;
    return static_cast<std::uint32_t>(std::max({std::min(c, max_contacts(p)), count, std::size_t{1}}));
}

}  // namespace

bool CollisionPipeline::update_response(Scene& scene, bool fresh) {
    bool changed = false;
    std::vector<bool> kept(pairs_.size());
    // The capacity each kept pair's contact states must have (0: not kept). A pair keeps its
    // capacity while its response stands (a rebuild for another pair does not shrink it back
    // into a regrowth) and grows it when it has more contacts; a new response, or one kept
    // across a state set from outside, starts from its contacts alone (a restart gets the
    // structure of its state, not of the run before it).
    std::vector<std::uint32_t> capacity(pairs_.size(), 0);
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
        ModelPair& p = *pairs_[k];
        const bool touching = p.contact_count() > 0;
        if (touching != p.touching) ++(touching ? started_ : ended_);
        p.touching = touching;
        // Contacts imply near boxes (the narrow phase runs only on near pairs), so a kept force
        // field is one whose pair touches or touched and is still near.
        kept[k] = touching || (!fresh && p.response != nullptr && pair_near(k));
        if (kept[k])
            capacity[k] = std::max(fresh || !p.response ? 0u : p.capacity, capacity_for(p, p.contact_count(), min_capacity_));
        if (kept[k] != (p.response != nullptr) || (p.response && capacity[k] != p.capacity)) changed = true;
    }
    if (!changed) return false;
    // The structure must depend on which pairs keep a force field, never on the order they
    // began in (a force field's place among its node's objects is its order of accumulation,
    // a contact node's place among its parent's children its order of propagation): it is the
    // structure that taking every response out with its contact nodes and putting those of the
    // kept pairs back in pair order would give, all of them after their node's other objects
    // and children. It is reached by editing only what changed: a pair whose response stands
    // with the same capacity keeps its nodes, states, mapping and force field; the others are
    // taken out, and the new ones inserted among the contact nodes and force fields already
    // there by pair order. (Taking all out and putting all back made and destroyed every
    // contact state at every change: in the 64-object pile a quarter of all instructions.)
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
        ModelPair& p = *pairs_[k];
        if (p.response && kept[k] && capacity[k] == p.capacity) continue;  // stays as it is
        if (p.response) {
            scene.remove_object(*p.response);
            p.response = nullptr;
            // Both sides' nodes (for a self pair, two children of the one model's node).
            for (Node*& n : p.contact_node) {
                scene.remove_node(*n);
                n = nullptr;
            }
            p.contact_state = {};
            p.contact_mapping = {};
        }
        p.capacity = 0;
    }
    // The pair order of the contact nodes (2 k + side) and force fields (k) in the scene.
    std::unordered_map<const Node*, std::uint64_t> node_key;
    std::unordered_map<const Object*, std::uint64_t> field_key;
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
        const ModelPair& p = *pairs_[k];
        if (!p.response) continue;
        node_key.emplace(p.contact_node[0], 2 * k);
        node_key.emplace(p.contact_node[1], 2 * k + 1);
        field_key.emplace(p.response, k);
    }
    // Where pair order puts key `key` among `items`: before the first contact item of a larger
    // key, else last.
    const auto position = [](const auto& items, const auto& keys, std::uint64_t key) {
        std::size_t i = 0;
        for (; i < items.size(); ++i)
            if (const auto it = keys.find(items[i]); it != keys.end() && it->second > key) break;
        return i;
    };
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
        ModelPair& p = *pairs_[k];
        if (!kept[k] || p.response) continue;  // not kept, or kept as it was
        p.capacity = capacity[k];
        CollisionModel& a = *p.first;
        CollisionModel& b = *p.second;
        // SOFA's contact mapper: a child node of each model's node, with a state of contact
        // points and the mapping that feeds it from the model's state.
        for (int side = 0; side < 2; ++side) {
            CollisionModel& m = side == 0 ? a : b;
            Node& parent = *m.node();
            const std::uint64_t key = 2 * k + static_cast<std::uint64_t>(side);
            Node& n = scene.add_node(parent, position(parent.children(), node_key, key),
                                     "contact" + std::to_string(k) + (side == 0 ? "a" : "b"), where());
            node_key.emplace(&n, key);
            auto state = std::make_unique<MechanicalObject<Vec3Types>>();
            state->resize(p.capacity);
            auto& s = static_cast<MechanicalObject<Vec3Types>&>(
                scene.add_object(n, std::move(state), "points", "MechanicalObject", where()));
            auto map = std::make_unique<ContactMapping>(p, side == 0, m.state(), s);
            p.contact_mapping[side] = map.get();
            scene.add_object(n, std::move(map), "mapping", "ContactMapping", where());
            p.contact_node[side] = &n;
            p.contact_state[side] = &s;
        }
        Node& at = !*a.simulated ? *b.node() : !*b.simulated ? *a.node() : common_ancestor(*a.node(), *b.node());
        auto ff = std::make_unique<PenaltyContactForceField>(p, *p.contact_state[0], *p.contact_state[1]);
        p.response = ff.get();
        scene.add_object(at, position(at.objects(), field_key, k), std::move(ff),
                         "contact " + StepBuilder::qualified(a) + " " + StepBuilder::qualified(b),
                         "PenalityContactForceField", where());
        field_key.emplace(p.response, k);
    }
    return true;
}

}  // namespace settee::sim
