//! `world_node`: the simulated world as a ROS 2 node. The shell is `world_node::ros`, the pure
//! core `world_node::core::WorldCore`, the parameters `world_node::settings::WorldParams`.

fn main() -> anyhow::Result<()> {
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build()?;
    rt.block_on(async {
        world_node::ros::run(formation_node::NodeShell::start("world_node", "/", std::env::args())?).await
    })
}
