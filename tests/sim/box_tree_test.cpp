// BoxTree (collision/box_tree.hpp): its query against the brute-force scan over every box
// (Aabb::near, ascending index), on random boxes, clustered ones and degenerate sets (zero-size
// boxes, identical boxes, one box, none, NaN), after build and after refits that move the boxes
// far from where the topology was built.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "settee/sim/collision/box_tree.hpp"

using namespace settee::sim;

namespace {

std::vector<std::uint32_t> scan(const std::vector<Aabb>& boxes, const Aabb& q, double margin) {
    std::vector<std::uint32_t> out;
    for (std::uint32_t j = 0; j < boxes.size(); ++j)
        if (boxes[j].near(q, margin)) out.push_back(j);
    return out;
}

Aabb random_box(std::mt19937_64& rng, double extent, double size) {
    std::uniform_real_distribution<double> at(-extent, extent), len(0.0, size);
    Aabb b;
    const Vec3 p(at(rng), at(rng), at(rng));
    b.add(p);
    b.add(p + Vec3(len(rng), len(rng), len(rng)));
    return b;
}

/// Every query box in `queries` finds the scan's set, in the scan's order; returns how many
/// queries found something (so a test can check it exercised more than empty results).
std::size_t check_queries(const BoxTree& tree, const std::vector<Aabb>& boxes, const std::vector<Aabb>& queries,
                          double margin) {
    std::size_t nonempty = 0;
    std::vector<std::uint32_t> found;
    for (const Aabb& q : queries) {
        tree.query(q, margin, boxes, found);
        const std::vector<std::uint32_t> truth = scan(boxes, q, margin);
        REQUIRE(found == truth);
        if (!truth.empty()) {
            REQUIRE(tree.may_meet(q, margin));
            ++nonempty;
        }
    }
    return nonempty;
}

}  // namespace

TEST_CASE("box tree queries find the boxes the brute-force scan finds, in index order", "[sim][collision]") {
    std::mt19937_64 rng(11);
    for (const std::size_t n : {2, 3, 4, 5, 7, 17, 64, 257, 1000}) {
        for (const double size : {0.0, 0.05, 0.5, 3.0}) {
            std::vector<Aabb> boxes(n);
            for (Aabb& b : boxes) b = random_box(rng, 5.0, size);
            BoxTree tree;
            tree.build(boxes);
            REQUIRE(tree.size() == n);
            std::vector<Aabb> queries(200);
            for (Aabb& q : queries) q = random_box(rng, 6.0, 1.0);
            for (const double margin : {0.0, 0.1, 1.0}) check_queries(tree, boxes, queries, margin);
            // The boxes themselves as queries: each finds at least itself.
            REQUIRE(check_queries(tree, boxes, boxes, 0.0) == n);

            // Refit after moving the boxes anywhere (the topology stays the rest one's): still
            // the scan's result, only slower.
            for (int round = 0; round < 3; ++round) {
                for (Aabb& b : boxes) b = random_box(rng, 5.0, size);
                tree.refit(boxes);
                for (const double margin : {0.0, 0.3}) check_queries(tree, boxes, queries, margin);
            }
        }
    }
}

TEST_CASE("box tree queries on degenerate sets agree with the scan", "[sim][collision]") {
    std::mt19937_64 rng(7);
    std::vector<Aabb> queries(100);
    for (Aabb& q : queries) q = random_box(rng, 2.0, 1.0);

    SECTION("no boxes: nothing is found") {
        BoxTree tree;
        tree.build({});
        const std::vector<Aabb> none;
        std::vector<std::uint32_t> found{42};
        tree.query(queries[0], 1.0, none, found);
        REQUIRE(found.empty());
        REQUIRE_FALSE(tree.may_meet(queries[0], 1e300));
        tree.refit({});
        REQUIRE(tree.node_count() == 0);
    }
    SECTION("one box") {
        const std::vector<Aabb> boxes{random_box(rng, 1.0, 0.5)};
        BoxTree tree;
        tree.build(boxes);
        REQUIRE(check_queries(tree, boxes, queries, 0.5) > 0);
        REQUIRE(check_queries(tree, boxes, boxes, 0.0) == 1);
    }
    SECTION("identical boxes, zero-size and not") {
        for (const double size : {0.0, 0.4}) {
            const std::vector<Aabb> boxes(100, random_box(rng, 1.0, size));
            BoxTree tree;
            tree.build(boxes);
            REQUIRE(tree.node_count() > 1);  // equal centres still split
            const std::size_t hits = check_queries(tree, boxes, queries, 0.5);
            REQUIRE(hits > 0);
            std::vector<std::uint32_t> found;
            tree.query(boxes[0], 0.0, boxes, found);
            REQUIRE(found.size() == boxes.size());
        }
    }
    SECTION("zero-size boxes on a plane and on a line, touching queries") {
        std::vector<Aabb> boxes;
        for (int i = 0; i < 30; ++i)
            for (int j = 0; j < 30; ++j) {
                Aabb b;
                b.add(Vec3(0.1 * i, 0.1 * j, 0.0));  // points of a grid in z = 0
                boxes.push_back(b);
            }
        for (int i = 0; i < 50; ++i) {
            Aabb b;
            b.add(Vec3(0.0, 0.0, 0.05 * i));  // points of a line
            boxes.push_back(b);
        }
        BoxTree tree;
        tree.build(boxes);
        // Queries whose faces lie exactly on grid coordinates (near() with margin 0 accepts a
        // touching box) and random ones.
        std::vector<Aabb> touching;
        for (int i = 0; i < 30; ++i) {
            Aabb q;
            q.add(Vec3(0.1 * i, 0.0, 0.0));
            q.add(Vec3(0.1 * i + 0.1, 0.1 * (i % 7), 0.05 * (i % 5)));
            touching.push_back(q);
        }
        REQUIRE(check_queries(tree, boxes, touching, 0.0) == touching.size());
        check_queries(tree, boxes, queries, 0.0);
        check_queries(tree, boxes, queries, 0.2);
    }
    SECTION("boxes with NaN coordinates: found as the scan finds them") {
        std::vector<Aabb> boxes(40);
        for (Aabb& b : boxes) b = random_box(rng, 5.0, 0.2);
        BoxTree tree;
        tree.build(boxes);
        // Box 17 is all NaN, so near everything (no comparison rejects it); box 3 has one NaN
        // end, so its other axes and ends still decide.
        boxes[17].min.setConstant(std::numeric_limits<double>::quiet_NaN());
        boxes[17].max.setConstant(std::numeric_limits<double>::quiet_NaN());
        boxes[3].max.x() = std::numeric_limits<double>::quiet_NaN();
        tree.refit(boxes);
        std::vector<Aabb> far(10);
        for (Aabb& q : far) q = random_box(rng, 100.0, 0.1);
        check_queries(tree, boxes, queries, 0.1);
        REQUIRE(check_queries(tree, boxes, far, 0.0) == far.size());
    }
}
