#pragma once
// A build spread over the ranks of an MPI job (docs/cluster.md): `mpirun -n N theatergen build
// X.json -o DIR`. Every rank builds one share of the tiles of the 3DTILES outputs
// (App::BuildOptions::shard = its rank, shards = N) into the shared output folder; once every
// rank is done, rank 0 runs the build without shards, which reuses those tiles and writes the
// levels above them, tileset.json and the other outputs: byte-identical to one process.
// Built with MPI when CMake finds it (THEATERGEN_MPI); without it, or outside an MPI job
// (no OMPI_COMM_WORLD_SIZE / PMI_SIZE / PMIX_RANK in the environment), one rank of one.
#include <string>

namespace tg {

struct ClusterRank {
  int rank = 0, size = 1;
  bool mpi = false;  // MPI was initialised (finalised by ~Cluster)
};

class Cluster {
 public:
  Cluster(int& argc, char**& argv);  // MPI_Init inside an MPI job
  ~Cluster();                        // MPI_Finalize
  Cluster(const Cluster&) = delete;
  Cluster& operator=(const Cluster&) = delete;
  [[nodiscard]] const ClusterRank& self() const { return self_; }
  // Waits until every rank got here; true when every rank passed ok (collective: every rank
  // must call it once).
  [[nodiscard]] bool allDone(bool ok) const;

 private:
  ClusterRank self_;
};

// "MPI 3.1" (the standard the library implements), or that there is none.
std::string clusterSupport();

}  // namespace tg
